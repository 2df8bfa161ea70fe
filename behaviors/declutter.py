"""Declutter: take the objects that hide cables off them, up to one per arm: both at once where
the backend moves both arms together and the safety gate accepts the two picks side by side
(:func:`skills.bimanual.run_together`), else one after the other."""

from __future__ import annotations

import logging
from dataclasses import replace

from py_trees.common import Access

from app.robot.robot_config import RobotConfig
from app.tree import keys
from app.tree.action_choice import choose_declutter, plan_declutter
from app.tree.episode_state import ActionChoice, Primitive, Refusal, refused
from app.tree.tree_config import TreeConfig
from behaviors.skill_execution import SkillExecution
from skills.bimanual import run_together
from skills.pick_and_place import PickAndPlace
from skills.sequence import SkillPlan

log = logging.getLogger(__name__)


class Declutter(SkillExecution):
    """Chooses the objects (see :mod:`app.tree.action_choice`), then picks and places each."""

    def __init__(self, tree: TreeConfig, robot: RobotConfig, name: str = "Declutter") -> None:
        super().__init__(name, Primitive.DECLUTTER, tree, robot)
        self.bb.register_key(key=keys.PERCEPTION, access=Access.READ)
        self.bb.register_key(key=keys.OCCLUDING, access=Access.READ)

    def setup(self, **kwargs) -> None:
        super().setup(**kwargs)
        self.pick = PickAndPlace(self.handles.kinematics, self.robot_cfg)
        self._together: tuple[float, float] | None = None

    def choose(self) -> ActionChoice | None:
        self.handles.backend.sync_kinematics()
        choice, refusals = choose_declutter(
            self.bb.get(keys.PERCEPTION),
            self.bb.get(keys.OCCLUDING),
            self.bb.get(keys.MEMORY),
            self.pick,
            self.handles.projection,
            self.robot_cfg,
            self.tree_cfg,
        )
        if choice is None:
            self.bb.set(keys.ACTION, refused(self.bb.get(keys.ACTION), refusals))
            # no object can come off: the explained-picture end stops waiting for them
            self.bb.get(keys.MEMORY).untakeable.extend(r.target_xy for r in refusals)
            return None
        self._pending = list(choice.more_targets)
        self._together = None
        if self._pending:
            choice = self._both_at_once(choice)
        return choice

    def _both_at_once(self, choice: ActionChoice) -> ActionChoice:
        """``choice`` with its next object taken by the other arm at the same time, when the
        backend and the gate allow it; else ``choice`` as it is (the next object waits its
        turn), with the reason logged."""
        second = self._pending[0]
        backend = self.handles.backend
        if not backend.supports_bimanual:
            log.info("declutter: one object after the other (the backend moves one arm at a time)")
            return choice
        kin = self.handles.kinematics
        other = "right" if choice.plan.arm == "left" else "left"
        height = self.robot_cfg.skills.declutter_object_height_m
        plan = plan_declutter(second, self.pick, self.handles.projection, height, other)
        if plan.ok:
            plan = run_together(choice.plan, plan, kin, self.robot_cfg)
        if not plan.ok:
            log.info("declutter: one object after the other: %s", plan.outcome.message)
            return choice
        self._pending = []
        self._together = second.centre_xy
        why = f"{choice.why}; object {second.object_id} at the same time by the {other} arm"
        return replace(choice, why=why, plan=plan)

    def job_targets(self) -> tuple[tuple[float, float], ...]:
        if self._together is not None:
            return (self._target, self._together)
        return (self._target,)

    def next_job(self) -> tuple[tuple[float, float], SkillPlan] | None:
        """The next object for the other arm (or, if it cannot, either arm)."""
        assert self.choice is not None
        height = self.robot_cfg.skills.declutter_object_height_m
        while self._pending:
            target = self._pending.pop(0)
            self.handles.backend.sync_kinematics()
            other = "right" if self._arm == "left" else "left"
            plan = plan_declutter(target, self.pick, self.handles.projection, height, other)
            if not plan.ok:
                plan = plan_declutter(target, self.pick, self.handles.projection, height)
            if plan.ok:
                # the step's record says every object it takes, and which arm took it
                why = f"{self.choice.why}; then object {target.object_id} by the {plan.arm} arm"
                self.choice = replace(self.choice, why=why)
                return target.centre_xy, plan
            refusal = Refusal(
                Primitive.DECLUTTER,
                target.centre_xy,
                f"{plan.outcome.status.value}: {plan.outcome.message}",
            )
            self.choice = replace(self.choice, refusals=self.choice.refusals + (refusal,))
        return None
