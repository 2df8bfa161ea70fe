"""Declutter: take the objects that hide cables off them (up to one per arm, in turn)."""

from __future__ import annotations

from dataclasses import replace

from py_trees.common import Access

from app.robot.robot_config import RobotConfig
from app.tree import keys
from app.tree.action_choice import choose_declutter, plan_declutter
from app.tree.episode_state import ActionChoice, Primitive, Refusal, refused
from app.tree.tree_config import TreeConfig
from behaviors.skill_execution import SkillExecution
from skills.pick_and_place import PickAndPlace
from skills.sequence import SkillPlan


class Declutter(SkillExecution):
    """Chooses the objects (see :mod:`app.tree.action_choice`), then picks and places each."""

    def __init__(self, tree: TreeConfig, robot: RobotConfig, name: str = "Declutter") -> None:
        super().__init__(name, Primitive.DECLUTTER, tree, robot)
        self.bb.register_key(key=keys.PERCEPTION, access=Access.READ)
        self.bb.register_key(key=keys.OCCLUDING, access=Access.READ)

    def setup(self, **kwargs) -> None:
        super().setup(**kwargs)
        self.pick = PickAndPlace(self.handles.kinematics, self.robot_cfg)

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
            return None
        self._pending = list(choice.more_targets)
        return choice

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
                return target.centre_xy, plan
            refusal = Refusal(
                Primitive.DECLUTTER,
                target.centre_xy,
                f"{plan.outcome.status.value}: {plan.outcome.message}",
            )
            self.choice = replace(self.choice, refusals=self.choice.refusals + (refusal,))
        return None
