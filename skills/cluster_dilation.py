"""Cluster Dilation: open the gripper inside a cluster and turn it to spread the cables.

From a :class:`~app.perception.dilation_plan.DilationPlan` (image pixels) the skill maps p*
onto the table and plans, for the arm of its choice:

1. close the gripper; a joint move to above p* at the approach height;
2. a straight line down to the push height (a contact move);
3. open the gripper fully (0.025 m per finger);
4. turn the wrist half a turn one way and back: joint moves of the last joint (joint 6),
   whose axis passes through the TCP, so the fingertips turn on the spot at the push height;
   the way with more room to the joint's limits is taken (``skills.dilation_turn_rad`` sets
   the turn; 0 leaves it out);
5. a straight line up to the approach height with the fingers still open, then close the
   gripper there, above the cables; a joint move home.

Step 5 lifts before it closes, where the paper closes first: fingers closing among the
cables pinch the ones between them and lift them with the gripper. Measured in the simulated
cell (``python run.py bench --tiers 4 --per-tier 3 --clutter none``, seeds 4000-4002), the
final percent correct went from 43.7 +- 3.4 with close-then-lift to 60.6 +- 9.8 with
lift-then-close, each of the three episodes ending higher.
"""

from __future__ import annotations

import numpy as np

from app.backends.backend import RobotBackend
from app.perception.dilation_plan import DilationPlan
from app.robot.kinematics import FINGER_RANGE_M, YumiKinematics
from app.robot.robot_config import RobotConfig
from skills.projection import TableProjection, to_table
from skills.sequence import (
    SequenceBuilder,
    SkillOutcome,
    SkillPlan,
    execute_plan,
    outside_workspace,
    plan_with_preferred_arm,
)

#: Index of the wrist's last joint (controller joint 6) in chain order.
WRIST_JOINT = 6
#: Yaws tried in turn: the nominal posture's (half a turn from world x), then across it.
_YAWS = (np.pi, np.pi / 2)


class ClusterDilation:
    """Plans and runs Cluster Dilations with the kinematics' current state as the start."""

    name = "cluster dilation"

    def __init__(
        self,
        kin: YumiKinematics,
        cfg: RobotConfig,
    ) -> None:
        self.kin = kin
        self.cfg = cfg
        self.push_z_m = cfg.contact_floor_z_m + cfg.skills.push_clearance_m
        self.approach_z_m = cfg.free_floor_z_m + cfg.skills.approach_clearance_m
        self.turn_rad = cfg.skills.dilation_turn_rad

    def plan(
        self, dilation: DilationPlan, projection: TableProjection, arm: str | None = None
    ) -> SkillPlan:
        """The dilation's full sequence (by ``arm``, or the preferred arm that can), or why
        not."""
        point = to_table(projection, dilation.point_xy)
        out_of_reach = outside_workspace(self.cfg, self.name, [("p*", point)])
        if out_of_reach is not None:
            return out_of_reach

        def build(b: SequenceBuilder, yaw_rad: float) -> None:
            b.gripper(0.0)
            b.approach([*point, self.approach_z_m], yaw_rad, "above p*")
            b.line_move([*point, self.push_z_m], "down into the cluster", contact=True)
            b.gripper(FINGER_RANGE_M[1])
            if self.turn_rad > 0.0:
                down = b.q.copy()
                lower, upper = self.kin.joint_limits(b.arm)
                room_up = upper[WRIST_JOINT] - down[WRIST_JOINT]
                room_down = down[WRIST_JOINT] - lower[WRIST_JOINT]
                turned = down.copy()
                turned[WRIST_JOINT] += self.turn_rad if room_up >= room_down else -self.turn_rad
                b.joint_move(turned, "turn the wrist", contact=True)
                b.joint_move(down, "turn the wrist back", contact=True)
            b.line_move([*point, self.approach_z_m], "lift with the fingers open", contact=True)
            b.gripper(0.0)
            b.joint_move(self.kin.nominal(b.arm), "home")

        return plan_with_preferred_arm(self.kin, self.cfg, self.name, point, _YAWS, build, arm)

    def execute(self, backend: RobotBackend, plan: SkillPlan) -> SkillOutcome:
        """Send ``plan`` through ``backend`` and wait for its end."""
        return execute_plan(backend, plan)
