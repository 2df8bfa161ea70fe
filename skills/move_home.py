"""Home: a joint move of one arm to its nominal posture (``robot.yaml``), out of the camera's
view of the workspace's middle."""

from __future__ import annotations

from app.backends.backend import ExecutionStatus, RobotBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from skills.sequence import PlanningError, SequenceBuilder, SkillOutcome, SkillPlan, execute_plan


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

    def execute(self, backend: RobotBackend, plan: SkillPlan) -> SkillOutcome:
        """Send ``plan`` through ``backend`` and wait for its end."""
        return execute_plan(backend, plan)
