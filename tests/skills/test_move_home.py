"""Home: a gated joint move to the nominal posture; refused from below the free-move floor."""

from __future__ import annotations

import numpy as np

from app.backends.backend import ExecutionStatus
from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig
from skills.move_home import MoveHome


def test_home_from_elsewhere(kin: YumiKinematics, cfg: RobotConfig) -> None:
    away = kin.solve_ik("right", [0.45, -0.3, 0.3], np.pi)
    assert away.q is not None
    fake = FakeBackend({"left": kin.arm_joints("left"), "right": away.q})
    gated = GatedBackend(fake, kin, cfg)
    gated.sync_kinematics()
    skill = MoveHome(kin, cfg)
    plan = skill.plan("right")
    assert plan.ok and len(plan.trajectories) == 1
    np.testing.assert_allclose(plan.trajectories[0].start, away.q)
    outcome = skill.execute(gated, plan)
    assert outcome.ok, outcome.message
    np.testing.assert_allclose(fake.joint_state()["right"], kin.nominal("right"))


def test_home_from_push_height_is_refused(kin: YumiKinematics, cfg: RobotConfig) -> None:
    low = kin.solve_ik("left", [0.35, 0.25, cfg.contact_floor_z_m + 0.002], np.pi)
    assert low.q is not None
    kin.set_arm_joints("left", low.q)
    plan = MoveHome(kin, cfg).plan("left")
    assert plan.outcome.status is ExecutionStatus.SAFETY_REFUSED
    assert "floor" in plan.outcome.message and plan.steps == ()


def test_unknown_arm(kin: YumiKinematics, cfg: RobotConfig) -> None:
    plan = MoveHome(kin, cfg).plan("third")
    assert plan.outcome.status is ExecutionStatus.PRECONDITION_FAILURE
