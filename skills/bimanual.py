"""Two arms' skill plans run at once, as one plan whose motions move both arms together.

:func:`run_together` takes two plans of the same skill, one per arm, each planned from the
robot's current state (so each has already passed the safety gate with the other arm standing
still), and lines them up: their gripper commands split each sequence into phases, and the
k-th motion of a phase of one arm runs together with the k-th motion of the same phase of the
other (a :class:`~app.robot.trajectory.BimanualMotion`); a motion with no partner runs alone,
the other arm waiting at the end of its previous one. The two sequences must have the same
number of gripper commands; both grippers then move together at each of those points (a
:class:`~skills.sequence.GripperPair`).

Every motion of the result is checked again by the gate from the state both arms will have
reached by then: a bimanual one with each arm against the other moving
(:func:`~app.robot.safety_gate.check_bimanual`), a single one against the other arm waiting.
When any check fails, the result is a failed plan with the gate's reasons and no steps (the
caller can still run the two plans one after the other).
"""

from __future__ import annotations

import logging

from app.backends.backend import ExecutionStatus
from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.safety_gate import check_bimanual, check_motion
from app.robot.trajectory import BimanualMotion, JointTrajectory
from skills.sequence import (
    BOTH_ARMS,
    GripperCommand,
    GripperPair,
    SkillOutcome,
    SkillPlan,
    Step,
)

log = logging.getLogger(__name__)


def _phases(plan: SkillPlan) -> tuple[list[list[JointTrajectory]], list[GripperCommand]]:
    """The plan's motions split at its gripper commands, and those commands."""
    phases: list[list[JointTrajectory]] = [[]]
    grippers: list[GripperCommand] = []
    for step in plan.steps:
        if isinstance(step, GripperCommand):
            grippers.append(step)
            phases.append([])
        elif isinstance(step, JointTrajectory):
            phases[-1].append(step)
        else:
            raise ValueError(f"{plan.skill}: a plan to run together moves one arm only")
    return phases, grippers


def _line_up(left: SkillPlan, right: SkillPlan) -> list[Step]:
    """The two sequences' steps, phase by phase, motions paired (see the module docstring)."""
    left_phases, left_grippers = _phases(left)
    right_phases, right_grippers = _phases(right)
    if len(left_grippers) != len(right_grippers):
        raise ValueError(
            f"the sequences do not line up: {len(left_grippers)} gripper commands for the "
            f"left arm, {len(right_grippers)} for the right"
        )
    steps: list[Step] = []
    for k, (ours, theirs) in enumerate(zip(left_phases, right_phases, strict=True)):
        for i in range(max(len(ours), len(theirs))):
            if i < len(ours) and i < len(theirs):
                steps.append(BimanualMotion(ours[i], theirs[i]))
            else:
                steps.append(ours[i] if i < len(ours) else theirs[i])
        if k < len(left_grippers):
            steps.append(GripperPair(left_grippers[k], right_grippers[k]))
    return steps


def _gate(steps: list[Step], kin: YumiKinematics, cfg: RobotConfig) -> list[str]:
    """The gate's reasons against the first step that fails, from the arms' current state
    on, each step starting where the ones before it left the arms."""
    saved = {arm: kin.arm_joints(arm) for arm in ("left", "right")}
    try:
        for n, step in enumerate(steps, start=1):
            if isinstance(step, GripperPair):
                continue
            if isinstance(step, BimanualMotion):
                verdict = check_bimanual(step, kin, cfg)
                moved = step.trajectories
            else:
                verdict = check_motion(step, kin, cfg)
                moved = (step,)
            if not verdict.ok:
                return [f"step {n}: {why}" for why in verdict.reasons]
            for traj in moved:
                kin.set_arm_joints(traj.arm, traj.goal)
    finally:
        for arm, q in saved.items():
            kin.set_arm_joints(arm, q)
    return []


def run_together(
    first: SkillPlan, second: SkillPlan, kin: YumiKinematics, cfg: RobotConfig
) -> SkillPlan:
    """One plan that runs ``first`` and ``second`` (the same skill, different arms, both
    planned from the current state) at once, or a failed plan that says why not."""
    skill = first.skill
    if not (first.ok and second.ok):
        failed = first if not first.ok else second
        return SkillPlan.failure(
            skill, failed.outcome.status, f"a plan to run together failed: {failed.outcome.message}"
        )
    if {first.arm, second.arm} != {"left", "right"}:
        return SkillPlan.failure(
            skill,
            ExecutionStatus.PRECONDITION_FAILURE,
            f"two plans run together need one arm each, got {first.arm} and {second.arm}",
        )
    left, right = (first, second) if first.arm == "left" else (second, first)
    try:
        steps = _line_up(left, right)
    except ValueError as exc:
        return SkillPlan.failure(skill, ExecutionStatus.PLANNING_FAILURE, str(exc))
    reasons = _gate(steps, kin, cfg)
    if reasons:
        return SkillPlan.failure(
            skill,
            ExecutionStatus.SAFETY_REFUSED,
            "both arms at once: refused by the safety gate: " + "; ".join(reasons),
        )
    log.info("%s: both arms at once, %d steps", skill, len(steps))
    return SkillPlan(skill, BOTH_ARMS, tuple(steps), SkillOutcome(ExecutionStatus.SUCCESS))
