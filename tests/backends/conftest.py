"""Fixtures of the backend tests: the shipped robot config, fresh kinematics, a fake behind
the gate."""

from __future__ import annotations

import pytest

from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig, load_robot_config


@pytest.fixture(scope="session")
def cfg() -> RobotConfig:
    return load_robot_config()


@pytest.fixture
def kin(cfg: RobotConfig) -> YumiKinematics:
    """Both arms at their nominal posture, grippers closed."""
    return YumiKinematics(cfg)


@pytest.fixture
def fake(kin: YumiKinematics) -> FakeBackend:
    """A fake with both arms at the nominal posture, moving instantly."""
    return FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS})


@pytest.fixture
def gated(fake: FakeBackend, kin: YumiKinematics, cfg: RobotConfig) -> GatedBackend:
    return GatedBackend(fake, kin, cfg)
