"""What every skill shares: motion sequences, their planning under the gate, their execution.

A skill plans first and moves afterwards. Its ``plan`` step returns a :class:`SkillPlan`: the
whole sequence of arm trajectories and gripper commands, each trajectory already checked by
the safety gate from the state the sequence will have reached by then, or a typed failure
with the reason and no steps. Nothing partial is ever planned, so nothing partial is sent.

:class:`SequenceBuilder` does the planning for one arm: it tracks where the arm will be after
each step, plans joint and straight-line moves from there (:mod:`app.robot.trajectory`) and
runs :func:`~app.robot.safety_gate.check_motion` on each with the arm put at the move's start
in the kinematics (restored afterwards) and the other arm where it is now.

A plan may also move both arms at once (:mod:`skills.bimanual` lines two arms' plans up into
one): its steps are then :class:`~app.robot.trajectory.BimanualMotion` values, or single-arm
trajectories while the other arm waits, and :class:`GripperPair` commands.

:class:`SequenceRunner` sends a plan's steps one by one through a backend without blocking:
each :meth:`SequenceRunner.tick` starts the next step once the previous motion has ended and
returns the skill's outcome when the sequence is over (``None`` while it runs), which is how
the behaviour tree polls a skill. :func:`execute_plan` is the blocking form.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from app.backends.backend import ExecutionStatus, MotionOutcome, RobotBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.safety_gate import check_motion
from app.robot.trajectory import (
    BimanualMotion,
    JointTrajectory,
    PlanResult,
    plan_joint_move,
    plan_line_move,
)
from skills.arm_choice import arm_preference

log = logging.getLogger(__name__)

#: A straight line shorter than this is left out of a sequence: the TCP is there already.
MIN_LINE_M = 1e-3
#: An approach the gate refuses as a joint move is tried from this far above its target (and
#: above where the arm is), then straight down.
TRANSIT_RISE_M = 0.05


@dataclass(frozen=True)
class GripperCommand:
    """Set the arm's finger opening (per finger, metres)."""

    arm: str
    opening_m: float


@dataclass(frozen=True)
class GripperPair:
    """Both arms' finger openings set at once (a step of a plan that moves both arms)."""

    left: GripperCommand
    right: GripperCommand


#: One step of a skill: an arm motion, both arms' motion at once, or a gripper command (or
#: both grippers' at once).
Step = JointTrajectory | BimanualMotion | GripperCommand | GripperPair

#: :attr:`SkillPlan.arm` of a plan that moves both arms.
BOTH_ARMS = "both"


def arm_phrase(arm: str | None) -> str:
    """Who moves, for people: "the left arm", "both arms" (for :data:`BOTH_ARMS`)."""
    return "both arms" if arm == BOTH_ARMS else f"the {arm} arm"


#: How a skill (its planning or its execution) ended, and why: the backends' typed outcome.
SkillOutcome = MotionOutcome


@dataclass(frozen=True)
class SkillPlan:
    """A skill's full motion sequence for ``arm`` (:data:`BOTH_ARMS` when it moves both), or
    (no steps) why there is none."""

    skill: str
    arm: str | None
    steps: tuple[Step, ...]
    outcome: SkillOutcome

    @property
    def ok(self) -> bool:
        return self.outcome.ok

    @property
    def trajectories(self) -> tuple[JointTrajectory, ...]:
        """Every arm trajectory of the plan, in order (a bimanual step's left one first)."""
        out: list[JointTrajectory] = []
        for step in self.steps:
            if isinstance(step, JointTrajectory):
                out.append(step)
            elif isinstance(step, BimanualMotion):
                out.extend(step.trajectories)
        return tuple(out)

    @property
    def arms(self) -> tuple[str, ...]:
        """The arms the plan moves, in the robot's order."""
        moved = {traj.arm for traj in self.trajectories}
        return tuple(arm for arm in ARMS if arm in moved)

    @property
    def who(self) -> str:
        """Who runs it, for people: "the left arm", "both arms"."""
        return arm_phrase(self.arm)

    @classmethod
    def failure(
        cls, skill: str, status: ExecutionStatus, message: str, arm: str | None = None
    ) -> SkillPlan:
        log.info("%s: no plan: %s", skill, message)
        return cls(skill, arm, (), SkillOutcome(status, message))


class PlanningError(Exception):
    """A step of a sequence cannot be planned; carries the typed status. Internal to the
    skills: their ``plan`` turns it into a failed :class:`SkillPlan`."""

    def __init__(self, status: ExecutionStatus, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


class SequenceBuilder:
    """Plans one arm's sequence step by step from the kinematics' current state."""

    def __init__(self, kin: YumiKinematics, cfg: RobotConfig, arm: str) -> None:
        self.kin = kin
        self.cfg = cfg
        self.arm = arm
        self.q = kin.arm_joints(arm)
        self.steps: list[Step] = []

    def ik(self, position: Sequence[float] | np.ndarray, yaw_rad: float, what: str) -> np.ndarray:
        """Joints reaching ``position`` at ``yaw_rad``, warm-started from the tracked joints."""
        result = self.kin.solve_ik(self.arm, position, yaw_rad, q_start=self.q)
        if not result.success:
            raise PlanningError(
                ExecutionStatus.PLANNING_FAILURE,
                f"{what}: no IK for the {self.arm} arm: {result.reason}",
            )
        assert result.q is not None
        return result.q

    def joint_move(self, goal: np.ndarray, what: str, *, contact: bool = False) -> None:
        """A joint-space move from the tracked joints to ``goal``."""
        result = plan_joint_move(self.kin, self.arm, goal, self.cfg, start=self.q, contact=contact)
        self._add(result, what)

    def approach(self, position: Sequence[float] | np.ndarray, yaw_rad: float, what: str) -> None:
        """To ``position`` with the gripper down at ``yaw_rad``: a joint move there, or, when
        the gate refuses it (a joint move's tool path is not straight: it can dip under the
        free-move floor or bulge out of the workspace), a joint move to a transit height
        :data:`TRANSIT_RISE_M` above it (and above where the arm is) and a straight line down.
        Both ways are checked whole; when neither passes, both reasons are raised."""
        target = np.asarray(position, dtype=float)
        goal = self.ik(target, yaw_rad, what)
        try:
            self.joint_move(goal, f"approach {what}")
            return
        except PlanningError as direct:
            if direct.status is not ExecutionStatus.SAFETY_REFUSED:
                raise
            first = direct
        here = self.kin.tcp_pose(self.arm, self.q).position
        ceiling = self.cfg.workspace.z_max_m - MIN_LINE_M
        transit = min(max(target[2], here[2]) + TRANSIT_RISE_M, ceiling)
        saved_q, saved_steps = self.q.copy(), list(self.steps)
        try:
            over = self.ik([target[0], target[1], transit], yaw_rad, f"{what}, from above")
            self.joint_move(over, f"approach {what} from above")
            self.line_move(target, f"down to {what}", contact=False)
        except PlanningError as exc:
            self.q, self.steps = saved_q, saved_steps
            raise PlanningError(
                first.status, f"{first.message}; from above: {exc.message}"
            ) from exc
        log.debug("%s arm: approached %s from above (%s)", self.arm, what, first.message)

    def line_move(
        self, position: Sequence[float] | np.ndarray, what: str, *, contact: bool
    ) -> None:
        """A straight TCP line from the tracked pose to ``position``, orientation kept; no
        step when the TCP is already within :data:`MIN_LINE_M` of it (IK leaves it up to its
        tolerance off, and the line planner cannot follow a line that short)."""
        here = self.kin.tcp_pose(self.arm, self.q).position
        if np.linalg.norm(np.asarray(position, dtype=float) - here) < MIN_LINE_M:
            return
        result = plan_line_move(
            self.kin, self.arm, position, self.cfg, start=self.q, contact=contact
        )
        self._add(result, what)

    def gripper(self, opening_m: float) -> None:
        self.steps.append(GripperCommand(self.arm, opening_m))

    def _add(self, result: PlanResult, what: str) -> None:
        if result.trajectory is None:
            raise PlanningError(ExecutionStatus.PLANNING_FAILURE, f"{what}: {result.reason}")
        traj = result.trajectory
        saved = self.kin.arm_joints(self.arm)
        try:
            self.kin.set_arm_joints(self.arm, traj.start)
            verdict = check_motion(traj, self.kin, self.cfg)
        finally:
            self.kin.set_arm_joints(self.arm, saved)
        if not verdict.ok:
            raise PlanningError(
                ExecutionStatus.SAFETY_REFUSED,
                f"{what}: refused by the safety gate: " + "; ".join(verdict.reasons),
            )
        self.steps.append(traj)
        self.q = traj.goal

    def plan(self, skill: str) -> SkillPlan:
        """The steps planned so far as a successful plan."""
        return SkillPlan(skill, self.arm, tuple(self.steps), SkillOutcome(ExecutionStatus.SUCCESS))


class SequenceRunner:
    """Sends ``plan``'s steps through ``backend`` one at a time, polled by :meth:`tick`."""

    def __init__(self, backend: RobotBackend, plan: SkillPlan) -> None:
        self.backend = backend
        self.plan = plan
        self._next = 0
        self._waiting = False
        self.outcome: SkillOutcome | None = None if plan.ok else plan.outcome

    def tick(self) -> SkillOutcome | None:
        """Advance the sequence: the outcome once it has ended, ``None`` while it runs."""
        while self.outcome is None:
            if self._waiting:
                status = self.backend.motion_status()
                if status.running:
                    return None
                self._waiting = False
                assert status.outcome is not None
                if not status.outcome.ok:
                    self._fail(status.outcome.status, status.outcome.message)
                    break
            if self._next == len(self.plan.steps):
                self.outcome = SkillOutcome(ExecutionStatus.SUCCESS)
                break
            step = self.plan.steps[self._next]
            self._next += 1
            if isinstance(step, GripperCommand):
                result = self.backend.set_gripper(step.arm, step.opening_m)
            elif isinstance(step, GripperPair):
                result = self.backend.set_grippers(
                    {"left": step.left.opening_m, "right": step.right.opening_m}
                )
            elif isinstance(step, BimanualMotion):
                result = self.backend.start_bimanual(step)
                self._waiting = result.ok
            else:
                result = self.backend.start_motion(step)
                self._waiting = result.ok
            if not result.ok:
                self._fail(result.status, result.message)
        return self.outcome

    def cancel(self) -> None:
        """Stop the running motion and end the sequence CANCELLED."""
        if self.outcome is None:
            self.backend.cancel()
            self.outcome = SkillOutcome(ExecutionStatus.CANCELLED, "cancelled on request")

    def _fail(self, status: ExecutionStatus, message: str) -> None:
        text = f"{self.plan.skill}, step {self._next} of {len(self.plan.steps)}: {message}"
        log.warning("%s", text)
        self.outcome = SkillOutcome(status, text)


def execute_plan(backend: RobotBackend, plan: SkillPlan, *, poll_s: float = 0.004) -> SkillOutcome:
    """Run ``plan`` to its end through ``backend`` (blocking), stepping its clock by ``poll_s``."""
    runner = SequenceRunner(backend, plan)
    while (outcome := runner.tick()) is None:
        backend.step(poll_s)
    return outcome


def plan_with_preferred_arm(
    kin: YumiKinematics,
    cfg: RobotConfig,
    skill: str,
    target_xy: Sequence[float],
    yaws: Sequence[float],
    build: Callable[[SequenceBuilder, float], None],
    arm: str | None = None,
) -> SkillPlan:
    """The first sequence ``build`` plans, trying the arms in order of preference for
    ``target_xy`` (or ``arm`` alone) and for each the gripper yaws ``yaws`` in order; when
    none plans, the preferred attempt's status with every attempt's reason."""
    arms = arm_preference(kin, target_xy) if arm is None else (arm,)
    failures: list[tuple[str, PlanningError]] = []
    for which in arms:
        for yaw in yaws:
            builder = SequenceBuilder(kin, cfg, which)
            try:
                build(builder, yaw)
            except PlanningError as exc:
                attempt = f"{which} arm at yaw {np.degrees(yaw):.0f} deg"
                log.debug("%s, %s: %s", skill, attempt, exc.message)
                failures.append((attempt, exc))
                continue
            plan = builder.plan(skill)
            log.info(
                "%s: %s arm, yaw %.0f deg, %d steps", skill, which, np.degrees(yaw), len(plan.steps)
            )
            return plan
    message = " | ".join(f"{attempt}: {exc.message}" for attempt, exc in failures)
    return SkillPlan.failure(skill, failures[0][1].status, message)


def outside_workspace(
    cfg: RobotConfig, skill: str, points: Sequence[tuple[str, Sequence[float]]]
) -> SkillPlan | None:
    """A failed plan naming the first of the table points ``points`` ((what, (x, y) m)) that
    lies outside the workspace's footprint, so that a target out of reach is refused in one
    line before any IK is tried; ``None`` when every point lies inside. The gate still checks
    every sample of every motion."""
    for what, xy in points:
        why = cfg.workspace.outside_text(what, float(xy[0]), float(xy[1]))
        if why is not None:
            return SkillPlan.failure(skill, ExecutionStatus.PRECONDITION_FAILURE, why)
    return None


def down_yaws(yaw_rad: float) -> tuple[float, float]:
    """A gripper-down yaw and its twin half a turn away (the gripper grips alike at both)."""
    return yaw_rad, yaw_rad + np.pi
