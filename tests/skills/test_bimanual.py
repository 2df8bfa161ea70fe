"""Two arms' plans run at once: how they are lined up, checked, refused and executed."""

from __future__ import annotations

import numpy as np

from app.backends.backend import ExecutionStatus
from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.safety_gate import check_bimanual, check_motion
from app.robot.trajectory import BimanualMotion, JointTrajectory
from skills.bimanual import run_together
from skills.pick_and_place import PickAndPlace
from skills.sequence import BOTH_ARMS, GripperPair, SkillPlan, execute_plan

HEIGHT_M = 0.04


def _picks(kin: YumiKinematics, cfg: RobotConfig, left_xy, right_xy) -> tuple[SkillPlan, SkillPlan]:
    pick = PickAndPlace(kin, cfg)
    left = pick.plan(left_xy, 0.4, HEIGHT_M, (0.2, 0.4), arm="left")
    right = pick.plan(right_xy, -1.0, HEIGHT_M, (0.18, -0.42), arm="right")
    assert left.ok and right.ok, (left.outcome.message, right.outcome.message)
    return left, right


def _motion_s(plan: SkillPlan) -> float:
    return sum(s.duration_s for s in plan.steps if isinstance(s, JointTrajectory | BimanualMotion))


def test_two_picks_far_apart_run_together_and_checked(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    left, right = _picks(kin, cfg, (0.35, 0.25), (0.40, -0.20))
    plan = run_together(right, left, kin, cfg)  # either order
    assert plan.ok, plan.outcome.message
    assert plan.arm == BOTH_ARMS and plan.arms == ARMS and plan.who == "both arms"
    together = [s for s in plan.steps if isinstance(s, BimanualMotion)]
    assert len(together) == len(left.trajectories) == len(right.trajectories)
    # each arm does its own sequence, in order, and both grippers act at the same points
    for arm, alone in (("left", left), ("right", right)):
        ours = [t for t in plan.trajectories if t.arm == arm]
        assert ours == list(alone.trajectories)
        grippers = [getattr(s, arm).opening_m for s in plan.steps if isinstance(s, GripperPair)]
        assert grippers == [0.025, 0.0, 0.025]
    # both grippers move together, between the pairs of motions
    kinds = ["G" if isinstance(s, GripperPair) else "M" for s in plan.steps]
    assert "".join(kinds) == "G" + "MM" + "G" + "MM" + "G" + "M"
    # every pair passes the gate from where the pairs before it left the arms
    saved = {arm: kin.arm_joints(arm) for arm in ARMS}
    for motion in together:
        for traj in motion.trajectories:
            kin.set_arm_joints(traj.arm, traj.start)
        assert check_bimanual(motion, kin, cfg).ok
    for arm, q in saved.items():
        kin.set_arm_joints(arm, q)
    # the point of it: the pair takes far less robot time than the two picks in turn
    assert _motion_s(plan) < 0.7 * (_motion_s(left) + _motion_s(right))


def test_picks_side_by_side_are_refused_together_though_each_plans_alone(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    left, right = _picks(kin, cfg, (0.35, 0.03), (0.35, -0.03))
    plan = run_together(left, right, kin, cfg)
    assert not plan.ok and plan.steps == ()
    assert plan.outcome.status is ExecutionStatus.SAFETY_REFUSED
    assert "arm collision" in plan.outcome.message


def test_plans_that_cannot_run_together_are_refused(kin: YumiKinematics, cfg: RobotConfig) -> None:
    left, right = _picks(kin, cfg, (0.35, 0.25), (0.40, -0.20))
    same = run_together(left, left, kin, cfg)
    assert same.outcome.status is ExecutionStatus.PRECONDITION_FAILURE
    assert "one arm each" in same.outcome.message
    failed = SkillPlan.failure("pick and place", ExecutionStatus.PLANNING_FAILURE, "no IK", "right")
    assert run_together(left, failed, kin, cfg).outcome.status is ExecutionStatus.PLANNING_FAILURE
    fewer = SkillPlan(right.skill, "right", right.steps[:-2], right.outcome)  # one gripper less
    unequal = run_together(left, fewer, kin, cfg)
    assert unequal.outcome.status is ExecutionStatus.PLANNING_FAILURE
    assert "do not line up" in unequal.outcome.message


def test_the_pair_runs_through_the_gate_on_a_backend_that_moves_both_arms(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    fake = FakeBackend({a: kin.arm_joints(a) for a in ARMS}, timed=True)
    gated = GatedBackend(fake, kin, cfg)
    left, right = _picks(kin, cfg, (0.35, 0.25), (0.40, -0.20))
    plan = run_together(left, right, kin, cfg)
    assert execute_plan(gated, plan).ok
    assert len(fake.bimanual_motions) == len(left.trajectories) and fake.motions == []
    for arm in ARMS:
        np.testing.assert_allclose(fake.joint_state()[arm], kin.nominal(arm), atol=1e-9)
    assert [c[0] for c in fake.gripper_commands] == ["left", "right"] * 3


class _OneArmAtATime(FakeBackend):
    supports_bimanual = False

    def start_bimanual(self, motion: BimanualMotion):
        return super(FakeBackend, self).start_bimanual(motion)


def test_a_backend_that_moves_one_arm_at_a_time_refuses_a_pair(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    inner = _OneArmAtATime({a: kin.arm_joints(a) for a in ARMS})
    gated = GatedBackend(inner, kin, cfg)
    assert not gated.supports_bimanual
    left, right = _picks(kin, cfg, (0.35, 0.25), (0.40, -0.20))
    outcome = execute_plan(gated, run_together(left, right, kin, cfg))
    assert outcome.status is ExecutionStatus.PRECONDITION_FAILURE
    assert "moves one arm at a time" in outcome.message and inner.bimanual_motions == []


def test_the_gate_refuses_a_colliding_pair_before_the_backend(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    fake = FakeBackend({a: kin.arm_joints(a) for a in ARMS})
    gated = GatedBackend(fake, kin, cfg)
    left, right = _picks(kin, cfg, (0.35, 0.03), (0.35, -0.03))
    # the two approaches, each fine alone, come together over the middle of the table
    pair = BimanualMotion(left.trajectories[0], right.trajectories[0])
    assert check_motion(pair.left, kin, cfg).ok and check_motion(pair.right, kin, cfg).ok
    outcome = gated.start_bimanual(pair)
    assert outcome.status is ExecutionStatus.SAFETY_REFUSED
    assert "left arm: arm collision" in outcome.message
    assert fake.bimanual_motions == [] and not fake.motion_status().running


def test_a_pair_waits_for_the_running_motion(kin: YumiKinematics, cfg: RobotConfig) -> None:
    fake = FakeBackend({a: kin.arm_joints(a) for a in ARMS}, timed=True)
    gated = GatedBackend(fake, kin, cfg)
    left, right = _picks(kin, cfg, (0.35, 0.25), (0.40, -0.20))
    assert gated.start_motion(left.trajectories[0]).ok
    outcome = gated.start_bimanual(BimanualMotion(left.trajectories[0], right.trajectories[0]))
    assert outcome.status is ExecutionStatus.PRECONDITION_FAILURE and "must wait" in outcome.message
