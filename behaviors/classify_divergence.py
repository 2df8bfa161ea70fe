"""Classify divergence points and choose the one to act on (the rule: app/tree/action_choice)."""

from __future__ import annotations

import py_trees
from py_trees.common import Access, Status

from app.robot.robot_config import RobotConfig
from app.tree import keys
from app.tree.action_choice import choose_divergence_action
from app.tree.episode_state import refused
from app.tree.tree_config import TreeConfig
from behaviors.handles import take_handles
from skills.cluster_dilation import ClusterDilation
from skills.divergence_push import DivergencePush


class ClassifyDivergence(py_trees.behaviour.Behaviour):
    """SUCCESS with the chosen, planned primitive written (a Cluster Dilation for a cluster, a
    Divergence Push for a tangential crossing); FAILURE, the refusals recorded, when no point
    can be acted on."""

    def __init__(self, tree: TreeConfig, robot: RobotConfig, name: str = "Classify") -> None:
        super().__init__(name)
        self.tree_cfg = tree
        self.robot_cfg = robot
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.PERCEPTION, keys.MEMORY):
            self.bb.register_key(key=key, access=Access.READ)
        for key in (keys.CHOICE, keys.ACTION):
            self.bb.register_key(key=key, access=Access.WRITE)

    def setup(self, **kwargs) -> None:
        self.handles = take_handles(self.name, kwargs)
        self.push = DivergencePush(self.handles.kinematics, self.robot_cfg)
        self.dilation = ClusterDilation(self.handles.kinematics, self.robot_cfg)

    def update(self) -> Status:
        result = self.bb.get(keys.PERCEPTION)
        if not result.divergence_points:
            self.feedback_message = "no divergence point"
            return Status.FAILURE
        self.handles.backend.sync_kinematics()
        choice, refusals = choose_divergence_action(
            result,
            self.bb.get(keys.MEMORY),
            self.tree_cfg,
            self.push,
            self.dilation,
            self.handles.projection,
        )
        if choice is None:
            self.bb.set(keys.ACTION, refused(self.bb.get(keys.ACTION), refusals))
            self.feedback_message = f"none of {len(result.divergence_points)} points actionable"
            return Status.FAILURE
        self.bb.set(keys.CHOICE, choice)
        self.feedback_message = f"{choice.primitive.value} at {choice.target_xy[0]:.0f}, " + (
            f"{choice.target_xy[1]:.0f}: {choice.why}"
        )
        return Status.SUCCESS
