"""Shared fixtures of the robot tests: the shipped robot config and a fresh kinematics object."""

from __future__ import annotations

import pytest

from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig, load_robot_config


@pytest.fixture(scope="session")
def cfg() -> RobotConfig:
    return load_robot_config()


@pytest.fixture
def kin(cfg: RobotConfig) -> YumiKinematics:
    """Both arms at their nominal posture, grippers closed."""
    return YumiKinematics(cfg)
