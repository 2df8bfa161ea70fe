"""The sequence builder's approach: a joint move where the gate passes one, else from above."""

from __future__ import annotations

import numpy as np
import pytest

from app.backends.backend import ExecutionStatus
from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.safety_gate import check_motion
from app.robot.trajectory import JointTrajectory
from skills.sequence import TRANSIT_RISE_M, PlanningError, SequenceBuilder


def test_an_approach_the_gate_passes_is_one_joint_move(kin: YumiKinematics, cfg: RobotConfig):
    b = SequenceBuilder(kin, cfg, "left")
    b.approach([0.35, 0.25, 0.25], np.pi, "the target")
    assert len(b.steps) == 1 and not b.steps[0].contact
    np.testing.assert_allclose(kin.tcp_pose("left", b.q).position, [0.35, 0.25, 0.25], atol=1e-3)


def test_a_joint_move_under_the_floor_is_replaced_by_one_from_above(
    kin: YumiKinematics, cfg: RobotConfig
):
    """Close to the robot, the right arm's joint move to 2 cm above the free-move floor dips
    under it; from 5 cm higher, then straight down, every sample passes the gate."""
    target, yaw = [0.249, 0.0, 0.25], 0.3
    direct = SequenceBuilder(kin, cfg, "right")
    with pytest.raises(PlanningError) as refused:
        direct.joint_move(direct.ik(target, yaw, "t"), "direct")
    assert refused.value.status is ExecutionStatus.SAFETY_REFUSED
    assert "floor" in refused.value.message
    b = SequenceBuilder(kin, cfg, "right")
    b.approach(target, yaw, "the target")
    over, down = b.steps
    assert isinstance(over, JointTrajectory) and isinstance(down, JointTrajectory)
    high = kin.tcp_pose("right", over.goal).position
    start_z = kin.tcp_pose("right").position[2]
    assert high[2] == pytest.approx(max(target[2], start_z) + TRANSIT_RISE_M, abs=1e-3)
    np.testing.assert_allclose(kin.tcp_pose("right", b.q).position, target, atol=1e-3)
    saved = kin.arm_joints("right")
    for traj in (over, down):
        kin.set_arm_joints("right", traj.start)
        assert check_motion(traj, kin, cfg).ok
    kin.set_arm_joints("right", saved)


def test_an_approach_neither_way_passes_says_both_reasons(kin: YumiKinematics, cfg: RobotConfig):
    """Next to the other arm's home: the joint move comes under the floor, and from above it
    runs into the other arm; nothing is planned."""
    b = SequenceBuilder(kin, cfg, "right")
    with pytest.raises(PlanningError) as refused:
        b.approach([0.2, 0.05, 0.25], np.pi, "the target")
    message = refused.value.message
    assert "floor" in message and "from above:" in message and "arm collision" in message
    assert b.steps == [] and np.allclose(b.q, kin.arm_joints("right"))
