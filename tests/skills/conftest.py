"""Fixtures and helpers of the skill tests: config, kinematics, a gated fake backend, an
affine pixel-to-table projection and checks on planned sequences."""

# Fixtures imported from another conftest are used by parameter name (pytest injects them).
# ruff: noqa: F811

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.safety_gate import check_motion
from skills.sequence import SkillPlan
from tests.backends.conftest import cfg, fake, gated, kin  # noqa: F401  (shared fixtures)

#: Metres per pixel of the fake camera.
SCALE_M = 0.0005


class AffineProjection:
    """A camera looking straight down: pixel (0, 0) at world ``origin`` (by default
    (0.55, 0.45)), image x to world -y and image y to world -x, ``scale_m`` a pixel (by
    default 0.5 mm)."""

    def __init__(
        self, scale_m: float = SCALE_M, origin: tuple[float, float] = (0.55, 0.45)
    ) -> None:
        self.scale_m = scale_m
        self.x0, self.y0 = origin

    def pixel_to_table(self, xy: Sequence[float]) -> tuple[float, float]:
        return self.x0 - self.scale_m * float(xy[1]), self.y0 - self.scale_m * float(xy[0])

    def table_to_pixel(self, x: float, y: float) -> tuple[float, float]:
        return (self.y0 - y) / self.scale_m, (self.x0 - x) / self.scale_m


@pytest.fixture
def projection() -> AffineProjection:
    return AffineProjection()


def assert_chained_and_gated(plan: SkillPlan, kin: YumiKinematics, cfg: RobotConfig) -> None:
    """Each trajectory starts where the previous one ends (the first at the arm's current
    joints) and passes the gate from there; the kinematics are left as they were."""
    assert plan.ok, plan.outcome.message
    assert plan.arm is not None
    saved = kin.arm_joints(plan.arm)
    q = saved
    for traj in plan.trajectories:
        assert traj.arm == plan.arm
        np.testing.assert_allclose(traj.start, q, atol=1e-9)
        kin.set_arm_joints(plan.arm, traj.start)
        verdict = check_motion(traj, kin, cfg)
        assert verdict.ok, verdict.reasons
        q = traj.goal
    kin.set_arm_joints(plan.arm, saved)
    np.testing.assert_allclose(plan.trajectories[-1].goal, kin.nominal(plan.arm), atol=1e-9)
