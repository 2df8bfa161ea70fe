"""The behaviour tests use the tree tests' fixtures."""

from tests.tree.conftest import (  # noqa: F401  (shared fixtures)
    cfg,
    kin,
    shallow_scene,
    shipped_cfg,
    steep_scene,
    trace_cfg,
)
