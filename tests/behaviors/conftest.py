"""The behaviour tests use the tree tests' fixtures."""

from tests.tree.conftest import (  # noqa: F401  (shared fixtures)
    cfg,
    explained_cfg,
    kin,
    shallow_scene,
    steep_scene,
    trace_cfg,
)
