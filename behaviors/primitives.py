"""Cluster Dilation and Divergence Push: run the primitive the classification chose."""

from __future__ import annotations

from app.robot.robot_config import RobotConfig
from app.tree.episode_state import Primitive
from app.tree.tree_config import TreeConfig
from behaviors.skill_execution import SkillExecution


class ClusterDilationBehaviour(SkillExecution):
    """Runs the chosen Cluster Dilation (FAILURE when the choice is another primitive)."""

    def __init__(self, tree: TreeConfig, robot: RobotConfig, name: str = "Cluster Dilation"):
        super().__init__(name, Primitive.DILATION, tree, robot)


class DivergencePushBehaviour(SkillExecution):
    """Runs the chosen Divergence Push (FAILURE when the choice is another primitive)."""

    def __init__(self, tree: TreeConfig, robot: RobotConfig, name: str = "Divergence Push"):
        super().__init__(name, Primitive.PUSH, tree, robot)
