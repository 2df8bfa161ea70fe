"""Fixtures of the tree tests: hand-made scenes, a gated fake backend showing them, and a
runner for whole episodes on it."""

# Fixtures imported from another conftest are used by parameter name (pytest injects them).
# ruff: noqa: F811

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.scenes.synthetic import render_paths
from app.tree.episode import EpisodeResult, EpisodeRunner
from app.tree.root import create_root
from app.tree.tree_config import TraceConfig, load_trace_config
from tests.perception.conftest import hubs_for, spec, straight, wave
from tests.robot.conftest import cfg, kin  # noqa: F401  (the robot tests' fixtures, shared)
from tests.skills.conftest import AffineProjection

W, H, CW = 960, 540, 6.0


def _ends() -> tuple[float, float]:
    hubs = hubs_for(W, H, CW)
    return hubs[0][2], hubs[1][0]


def _straight(angle_deg: float, offset_at_hubs: float) -> np.ndarray:
    """A straight cable through the image centre at ``angle_deg``, bent near the hubs."""
    return straight(*_ends(), H / 2, angle_deg, offset_at_hubs)


def render(paths: list[np.ndarray], seed: int = 0) -> np.ndarray:
    return render_paths(paths, spec(W, H, CW), seed=seed, hubs=hubs_for(W, H, CW)).image


@pytest.fixture(scope="session")
def steep_scene() -> np.ndarray:
    """Two cables crossing only steeply: perception resolves both pairs."""
    x0, x1 = _ends()
    return render([wave(x0, x1, H / 2 - 12, 130, 2.0), wave(x0, x1, H / 2 + 12, 130, 2.0, np.pi)])


@pytest.fixture(scope="session")
def shallow_scene() -> np.ndarray:
    """Two cables crossing at 4 degrees: a long overlap with a tangential divergence point."""
    return render([_straight(2.0, -20.0), _straight(-2.0, 20.0)])


@pytest.fixture(scope="session")
def explained_cfg() -> TraceConfig:
    """The shipped config: an episode ends on resolved pairs, where the traces explain the
    picture, or at T_max."""
    cfg = load_trace_config()
    assert cfg.tree.explained_max_untraced_share == 0.005, "the tests here expect 0.005"
    return cfg


@pytest.fixture(scope="session")
def trace_cfg(explained_cfg: TraceConfig) -> TraceConfig:
    """The shipped config with the paper's end alone: resolved pairs or T_max."""
    return with_tree(explained_cfg, explained_max_untraced_share=0.0)


def with_tree(config: TraceConfig, **changes) -> TraceConfig:
    return dataclasses.replace(config, tree=dataclasses.replace(config.tree, **changes))


@pytest.fixture
def fake(kin: YumiKinematics, steep_scene: np.ndarray) -> FakeBackend:
    return FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS}, image=steep_scene)


def run_episode(
    config: TraceConfig,
    inner: FakeBackend,
    kin: YumiKinematics,
    projection=None,
    on_step=None,
) -> EpisodeResult:
    """A whole episode of ``config``'s tree on ``inner`` behind the gate."""
    backend = GatedBackend(inner, kin, config.robot)
    runner = EpisodeRunner(
        create_root(config),
        backend,
        kin,
        projection or AffineProjection(),
        config.robot,
        config.tree.tick_period_s,
        on_step=on_step,
    )
    return runner.run()
