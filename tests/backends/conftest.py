"""Fixtures of the backend tests: the robot tests' config and kinematics, and a fake behind
the gate."""

# Fixtures imported from another conftest are used by parameter name (pytest injects them).
# ruff: noqa: F811

from __future__ import annotations

import pytest

from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from tests.robot.conftest import cfg, kin  # noqa: F401  (the robot tests' fixtures, shared)


@pytest.fixture
def fake(kin: YumiKinematics) -> FakeBackend:
    """A fake with both arms at the nominal posture, moving instantly."""
    return FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS})


@pytest.fixture
def gated(fake: FakeBackend, kin: YumiKinematics, cfg: RobotConfig) -> GatedBackend:
    return GatedBackend(fake, kin, cfg)
