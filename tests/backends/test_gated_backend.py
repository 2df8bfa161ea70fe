"""The gated backend refuses every bad motion before the inner backend sees it."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from app.backends.backend import ExecutionStatus
from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.trajectory import JointTrajectory, plan_joint_move, plan_line_move


def ik(kin: YumiKinematics, arm: str, position: list[float], yaw: float = np.pi) -> np.ndarray:
    result = kin.solve_ik(arm, position, yaw)
    assert result.q is not None, result.reason
    return result.q


def joint_to(
    kin: YumiKinematics, cfg: RobotConfig, q: np.ndarray, start: np.ndarray | None = None
) -> JointTrajectory:
    plan = plan_joint_move(kin, "left", q, cfg, start=start)
    assert plan.trajectory is not None, plan.reason
    return plan.trajectory


def bad_start(kin: YumiKinematics, cfg: RobotConfig) -> JointTrajectory:
    start = ik(kin, "left", [0.35, 0.3, 0.3])
    return joint_to(kin, cfg, kin.nominal("left"), start=start)


def below_floor(kin: YumiKinematics, cfg: RobotConfig) -> JointTrajectory:
    """A free (not contact) move down to the push height."""
    q = ik(kin, "left", [0.35, 0.25, cfg.contact_floor_z_m + 0.002])
    return joint_to(kin, cfg, q)


def outside_box(kin: YumiKinematics, cfg: RobotConfig) -> JointTrajectory:
    return joint_to(kin, cfg, ik(kin, "left", [cfg.workspace.x_max_m + 0.02, 0.05, 0.3]))


def too_fast(kin: YumiKinematics, cfg: RobotConfig) -> JointTrajectory:
    traj = joint_to(kin, cfg, ik(kin, "left", [0.4, 0.3, 0.3]))
    return dataclasses.replace(traj, times_s=0.25 * traj.times_s)


def past_joint_limit(kin: YumiKinematics, cfg: RobotConfig) -> JointTrajectory:
    traj = joint_to(kin, cfg, ik(kin, "left", [0.4, 0.3, 0.3]))
    positions = traj.positions_rad.copy()
    positions[-1, 6] = kin.joint_limits("left")[1][6] + 0.1
    return dataclasses.replace(traj, positions_rad=positions)


def malformed(kin: YumiKinematics, cfg: RobotConfig) -> JointTrajectory:
    traj = joint_to(kin, cfg, ik(kin, "left", [0.4, 0.3, 0.3]))
    positions = traj.positions_rad.copy()
    positions[3, 2] = np.nan
    return dataclasses.replace(traj, positions_rad=positions)


def into_the_other_arm(kin: YumiKinematics, cfg: RobotConfig) -> JointTrajectory:
    plan = plan_line_move(kin, "left", [0.35, -0.2, 0.3], cfg)
    if plan.trajectory is None:  # the line may not be followable: a joint move does as well
        return joint_to(kin, cfg, ik(kin, "left", [0.35, -0.2, 0.3]))
    return plan.trajectory


BAD: dict[str, tuple[Callable[[YumiKinematics, RobotConfig], JointTrajectory], str]] = {
    "start": (bad_start, "start:"),
    "floor": (below_floor, "floor:"),
    "workspace": (outside_box, "workspace:"),
    "speed": (too_fast, "velocity"),
    "joint limit": (past_joint_limit, "joint limit:"),
    "malformed": (malformed, "malformed"),
    "collision": (into_the_other_arm, "arm collision"),
}


@pytest.mark.parametrize("kind", list(BAD))
def test_refused_motion_never_reaches_the_inner_backend(
    kind: str, gated: GatedBackend, fake: FakeBackend, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    make, expected = BAD[kind]
    traj = make(kin, cfg)
    outcome = gated.start_motion(traj)
    assert outcome.status is ExecutionStatus.SAFETY_REFUSED
    assert expected in outcome.message
    assert fake.motions == []
    assert gated.execute(traj).status is ExecutionStatus.SAFETY_REFUSED
    assert fake.motions == []
    np.testing.assert_allclose(fake.joint_state()["left"], kin.nominal("left"))


def test_good_motion_passes_and_the_gate_follows_the_state(
    gated: GatedBackend, fake: FakeBackend, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    q = ik(kin, "left", [0.4, 0.3, 0.3])
    out = joint_to(kin, cfg, q)
    assert gated.start_motion(out).ok
    back = joint_to(kin, cfg, kin.nominal("left"), start=q)
    assert gated.start_motion(back).ok  # starts where the fake now is
    assert fake.motions == [out, back]
    assert gated.start_motion(out).ok
    # the same motion again starts at nominal, where the arm no longer is
    assert gated.start_motion(out).status is ExecutionStatus.SAFETY_REFUSED
    assert len(fake.motions) == 3


def test_no_motion_while_one_runs(kin: YumiKinematics, cfg: RobotConfig) -> None:
    fake = FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS}, timed=True)
    gated = GatedBackend(fake, kin, cfg)
    traj = joint_to(kin, cfg, ik(kin, "left", [0.4, 0.3, 0.3]))
    assert gated.start_motion(traj).ok
    other = plan_joint_move(kin, "right", ik(kin, "right", [0.4, -0.3, 0.3]), cfg).trajectory
    assert other is not None
    assert gated.start_motion(other).status is ExecutionStatus.PRECONDITION_FAILURE
    assert fake.motions == [traj]


@pytest.mark.parametrize(("arm", "opening"), [("left", 0.03), ("left", -0.001), ("top", 0.01)])
def test_bad_gripper_command_is_refused(
    arm: str, opening: float, gated: GatedBackend, fake: FakeBackend
) -> None:
    assert gated.set_gripper(arm, opening).status is ExecutionStatus.PRECONDITION_FAILURE
    # with a good command beside it, neither is sent
    both = gated.set_grippers({"right": 0.01, arm: opening})
    assert both.status is ExecutionStatus.PRECONDITION_FAILURE
    assert fake.gripper_commands == []


def test_gripper_command_passes(
    gated: GatedBackend, fake: FakeBackend, kin: YumiKinematics
) -> None:
    assert gated.set_gripper("left", 0.025).ok
    assert fake.gripper_commands == [("left", 0.025)]
    assert kin.gripper_opening("left") == pytest.approx(0.025)
    assert gated.set_grippers({"left": 0.0, "right": 0.01}).ok
    assert fake.gripper_commands[1:] == [("left", 0.0), ("right", 0.01)]
    assert kin.gripper_opening("right") == pytest.approx(0.01)
