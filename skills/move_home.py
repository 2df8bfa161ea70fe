"""Home: a joint move of one arm to its nominal posture (``robot.yaml``), out of the camera's
view of the workspace's middle; after a failed primitive (the arm stopped low, among the
cables), a straight lift to the approach height first."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from app.backends.backend import ExecutionStatus, RobotBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from skills.sequence import (
    BOTH_ARMS,
    PlanningError,
    SequenceBuilder,
    SkillOutcome,
    SkillPlan,
    execute_plan,
)


class MoveHome:
    """Plans and runs an arm's move home from where the kinematics say it is."""

    name = "move home"

    def __init__(self, kin: YumiKinematics, cfg: RobotConfig) -> None:
        self.kin = kin
        self.cfg = cfg

    def plan(self, arm: str) -> SkillPlan:
        """The joint move home of ``arm``, checked by the gate, or why there is none (from
        below the free-move floor the gate refuses it: lift first)."""
        if arm not in ARMS:
            return SkillPlan.failure(
                self.name, ExecutionStatus.PRECONDITION_FAILURE, f"unknown arm {arm!r}"
            )
        builder = SequenceBuilder(self.kin, self.cfg, arm)
        try:
            builder.joint_move(self.kin.nominal(arm), "home")
        except PlanningError as exc:
            return SkillPlan.failure(self.name, exc.status, exc.message, arm)
        return builder.plan(self.name)

    def plan_recovery(self, arm: str) -> SkillPlan:
        """Home from wherever ``arm`` stopped: a straight line up to the approach height when
        the TCP is below it (a contact move, as the arm may be among the cables), then the
        joint move home."""
        if arm not in ARMS:
            return SkillPlan.failure(
                self.name, ExecutionStatus.PRECONDITION_FAILURE, f"unknown arm {arm!r}"
            )
        builder = SequenceBuilder(self.kin, self.cfg, arm)
        approach_z = self.cfg.free_floor_z_m + self.cfg.skills.approach_clearance_m
        tcp = self.kin.tcp_pose(arm, builder.q).position
        try:
            if tcp[2] < approach_z:
                builder.line_move([tcp[0], tcp[1], approach_z], "lift", contact=True)
            builder.joint_move(self.kin.nominal(arm), "home")
        except PlanningError as exc:
            return SkillPlan.failure(self.name, exc.status, exc.message, arm)
        return builder.plan(self.name)

    def plan_recovery_of(self, arms: Sequence[str]) -> SkillPlan:
        """:meth:`plan_recovery` of each of ``arms``, one after the other, as one plan (arm
        :data:`~skills.sequence.BOTH_ARMS` for two); the first that cannot be planned is
        the answer."""
        plans = [self.plan_recovery(arm) for arm in arms]
        for plan in plans:
            if not plan.ok:
                return plan
        if len(plans) == 1:
            return plans[0]
        steps = tuple(step for plan in plans for step in plan.steps)
        return replace(plans[0], arm=BOTH_ARMS, steps=steps)

    def execute(self, backend: RobotBackend, plan: SkillPlan) -> SkillOutcome:
        """Send ``plan`` through ``backend`` and wait for its end."""
        return execute_plan(backend, plan)
