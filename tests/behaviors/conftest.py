"""The behaviour tests use the tree tests' fixtures."""

from tests.tree.conftest import cfg, kin, trace_cfg  # noqa: F401  (shared fixtures)
