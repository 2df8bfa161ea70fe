"""The fake backend records every command and moves its arms along the trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from app.backends.backend import ExecutionStatus, MotionOutcome
from app.backends.fake_backend import FakeBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.trajectory import JointTrajectory, plan_joint_move


def joint_move(kin: YumiKinematics, cfg: RobotConfig, arm: str = "left") -> JointTrajectory:
    result = kin.solve_ik(arm, [0.35, 0.3 if arm == "left" else -0.3, 0.26], np.pi)
    assert result.q is not None
    plan = plan_joint_move(kin, arm, result.q, cfg)
    assert plan.trajectory is not None
    return plan.trajectory


def test_instant_motion_moves_to_the_end_and_is_recorded(
    fake: FakeBackend, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    traj = joint_move(kin, cfg)
    before = fake.joint_state()
    assert fake.motion_status().outcome is None
    assert fake.start_motion(traj).ok
    status = fake.motion_status()
    assert not status.running and status.outcome is not None and status.outcome.ok
    np.testing.assert_allclose(fake.joint_state()["left"], traj.goal)
    np.testing.assert_allclose(fake.joint_state()["right"], before["right"])
    assert fake.motions == [traj]


def test_timed_motion_runs_on_the_backend_clock(kin: YumiKinematics, cfg: RobotConfig) -> None:
    fake = FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS}, timed=True)
    traj = joint_move(kin, cfg)
    assert fake.start_motion(traj).ok
    assert fake.motion_status().running
    busy = fake.start_motion(traj)
    assert busy.status is ExecutionStatus.PRECONDITION_FAILURE
    fake.step(0.5 * traj.duration_s)
    assert fake.motion_status().running
    middle = fake.joint_state()["left"]
    assert not np.allclose(middle, traj.start) and not np.allclose(middle, traj.goal)
    fake.step(traj.duration_s)
    assert fake.motion_status().outcome == MotionOutcome.success()
    np.testing.assert_allclose(fake.joint_state()["left"], traj.goal)
    assert fake.now_s() == pytest.approx(1.5 * traj.duration_s)


def test_cancel_stops_the_arm_where_it_is(kin: YumiKinematics, cfg: RobotConfig) -> None:
    fake = FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS}, timed=True)
    traj = joint_move(kin, cfg)
    fake.start_motion(traj)
    fake.step(0.3 * traj.duration_s)
    fake.cancel()
    status = fake.motion_status()
    assert not status.running
    assert status.outcome is not None and status.outcome.status is ExecutionStatus.CANCELLED
    stopped = fake.joint_state()["left"]
    fake.step(traj.duration_s)
    np.testing.assert_allclose(fake.joint_state()["left"], stopped)
    assert not np.allclose(stopped, traj.goal)


def test_fail_next_motion_fails_halfway_once(
    fake: FakeBackend, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    traj = joint_move(kin, cfg)
    fake.fail_next_motion("gripper jammed")
    assert fake.start_motion(traj).ok  # accepted; it fails while moving
    outcome = fake.motion_status().outcome
    assert outcome is not None and outcome.status is ExecutionStatus.EXECUTION_FAILURE
    assert outcome.message == "gripper jammed"
    assert not np.allclose(fake.joint_state()["left"], traj.goal)
    assert fake.execute(traj).ok  # only the next motion fails
    np.testing.assert_allclose(fake.joint_state()["left"], traj.goal)


def test_blocking_execute_steps_the_clock(kin: YumiKinematics, cfg: RobotConfig) -> None:
    fake = FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS}, timed=True)
    traj = joint_move(kin, cfg, "right")
    assert fake.execute(traj).ok
    assert fake.now_s() >= traj.duration_s
    np.testing.assert_allclose(fake.joint_state()["right"], traj.goal)


def test_gripper_and_image(kin: YumiKinematics) -> None:
    image = np.full((4, 6, 3), 7, np.uint8)
    fake = FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS}, image=image)
    assert fake.set_gripper("right", 0.02).ok
    assert fake.gripper_commands == [("right", 0.02)]
    assert fake.gripper_state() == {"left": 0.0, "right": 0.02}
    np.testing.assert_array_equal(fake.capture_image(), image)
    assert fake.set_gripper("middle", 0.0).status is ExecutionStatus.PRECONDITION_FAILURE
