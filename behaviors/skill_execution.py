"""What the primitives' behaviours share: running the chosen skill plan on the backend without
blocking, recovering the arm after a failure, and recording what happened.

A primitive's behaviour returns SUCCESS once its primitive has run, whatever the outcome (the
outcome goes into the step's record and the attempt memory: the step is over either way, the
next one sees what changed), and FAILURE only when it had nothing to run, so that the tree
tries its next option. The skill's motions are started in ``initialise`` and polled in
``update`` on the backend's clock; ``terminate`` cancels a motion still running. When a
motion fails (the arm blocked, a step refused), the arm (each arm of a bimanual plan, in
turn) goes home by a lift and a joint move before the step ends. A backend fault (an
exception, or a BACKEND_FAULT outcome) or a step that runs past ``step_timeout_s`` ends the
episode: nothing more is sent.
"""

from __future__ import annotations

import logging

import py_trees
from py_trees.common import Access, Status

from app.backends.backend import ExecutionStatus, MotionOutcome
from app.errors import TraceError
from app.robot.robot_config import RobotConfig
from app.tree import keys
from app.tree.episode_state import (
    ActionChoice,
    EndReason,
    EpisodeEnd,
    Primitive,
    StepAction,
)
from app.tree.tree_config import TreeConfig
from behaviors.handles import take_handles
from skills.move_home import MoveHome
from skills.sequence import SequenceRunner, SkillPlan

log = logging.getLogger(__name__)


class SkillExecution(py_trees.behaviour.Behaviour):
    """Runs the step's :class:`ActionChoice` when it is this behaviour's ``primitive``."""

    primitive: Primitive

    def __init__(self, name: str, primitive: Primitive, tree: TreeConfig, robot: RobotConfig):
        super().__init__(name)
        self.primitive = primitive
        self.tree_cfg = tree
        self.robot_cfg = robot
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.STEP, keys.CHOICE, keys.MEMORY):
            self.bb.register_key(key=key, access=Access.READ)
        for key in (keys.ACTION, keys.END):
            self.bb.register_key(key=key, access=Access.WRITE)
        self._runner: SequenceRunner | None = None
        self.choice: ActionChoice | None = None

    def setup(self, **kwargs) -> None:
        self.handles = take_handles(self.name, kwargs)
        self.home = MoveHome(self.handles.kinematics, self.robot_cfg)

    # -- hooks -------------------------------------------------------------------------
    def choose(self) -> ActionChoice | None:
        """The step's choice for this primitive: the one on the blackboard, by default."""
        choice = self.bb.get(keys.CHOICE)
        return choice if choice is not None and choice.primitive is self.primitive else None

    def next_job(self) -> tuple[tuple[float, float], SkillPlan] | None:
        """The next job once one has succeeded (None: no more). One job by default."""
        return None

    def job_targets(self) -> tuple[tuple[float, float], ...]:
        """Where the job that just ended acted (image pixels), for the attempt memory: its
        target by default."""
        return (self._target,)

    # -- the state machine -------------------------------------------------------------
    def initialise(self) -> None:
        self._runner = None
        self._outcome: MotionOutcome | None = None
        self._recovering = False
        self._arm: str | None = None
        self.choice = self.choose()
        if self.choice is None:
            return
        self._t0 = self.handles.backend.now_s()
        self._start(self.choice.target_xy, self.choice.plan)

    def _start(self, target_xy: tuple[float, float], plan: SkillPlan) -> None:
        self._target = target_xy
        self._arm = self._arm or plan.arm
        self._runner = SequenceRunner(self.handles.backend, plan)
        self.feedback_message = f"{plan.skill} by {plan.who}"

    def update(self) -> Status:
        if self.choice is None:
            self.feedback_message = f"no {self.primitive.value} chosen"
            return Status.FAILURE
        backend = self.handles.backend
        try:
            while True:
                assert self._runner is not None
                outcome = self._runner.tick()
                if outcome is None:
                    if backend.now_s() - self._t0 > self.tree_cfg.step_timeout_s:
                        self._runner.cancel()
                        return self._fault(
                            f"the {self.primitive.value} ran past "
                            f"{self.tree_cfg.step_timeout_s:.0f} s"
                        )
                    return Status.RUNNING
                if outcome.status is ExecutionStatus.BACKEND_FAULT:
                    return self._fault(outcome.message)
                if self._recovering:
                    if not outcome.ok:
                        return self._fault(f"the arm cannot go home: {outcome.message}")
                    return self._finish()
                for target in self.job_targets():
                    self.bb.get(keys.MEMORY).record(
                        self.primitive, target, self.bb.get(keys.STEP), outcome.ok
                    )
                if not outcome.ok:
                    self._outcome = outcome
                    if not self._recover(self._runner.plan.arms):
                        return self._finish()
                    continue
                self._outcome = outcome
                job = self.next_job()
                if job is None:
                    return self._finish()
                self._start(*job)
        except TraceError as exc:
            return self._fault(f"backend error: {exc}")

    def _recover(self, arms: tuple[str, ...]) -> bool:
        """Start the failed plan's arms' way home (one after the other); False when it
        cannot be planned (the episode's end then sends the robot home if it can)."""
        if not arms:
            return False
        self.handles.backend.sync_kinematics()
        plan = self.home.plan_recovery_of(arms)
        if not plan.ok:
            log.warning("after the failed %s: %s", self.primitive.value, plan.outcome.message)
            return False
        self._recovering = True
        self._runner = SequenceRunner(self.handles.backend, plan)
        return True

    def _record(self) -> None:
        assert self.choice is not None
        previous = self.bb.get(keys.ACTION)
        refusals = (previous.refusals if previous is not None else ()) + self.choice.refusals
        self.bb.set(
            keys.ACTION,
            StepAction(
                self.primitive,
                self.choice.target_xy,
                self.choice.why,
                self._arm,
                self._outcome,
                refusals,
                self.handles.backend.now_s() - self._t0,
            ),
        )

    def _finish(self) -> Status:
        self._record()
        assert self._outcome is not None
        status = "done" if self._outcome.ok else f"failed: {self._outcome.message}"
        self.feedback_message = f"{self.primitive.value} {status}"
        log.info("step %d: %s %s", self.bb.get(keys.STEP), self.primitive.value, status)
        return Status.SUCCESS

    def _fault(self, message: str) -> Status:
        self._outcome = MotionOutcome(ExecutionStatus.BACKEND_FAULT, message)
        self._record()
        self.bb.set(keys.END, EpisodeEnd(EndReason.FAULT, message))
        self.feedback_message = f"fault: {message}"
        log.error("step %d: %s", self.bb.get(keys.STEP), message)
        return Status.SUCCESS

    def terminate(self, new_status: Status) -> None:
        running = self._runner is not None and self._runner.outcome is None
        if new_status is Status.INVALID and running:
            assert self._runner is not None
            self._runner.cancel()
