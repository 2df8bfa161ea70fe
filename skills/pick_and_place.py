"""Declutter: pick an object off the cables at its centre and put it down at a drop point.

Given the object's centre on the table (world x, y, metres), the direction of its short side
and its height, the skill plans, for the arm of its choice:

1. open the gripper fully; a joint move to above the object (its top plus
   ``skills.lift_clearance_m``, at least the approach height);
2. a straight line down to the grasp height, half the object's height above the table (at
   least the push height);
3. close the gripper across the short side: the fingers' opening direction (the TCP's x
   axis) along the short side;
4. a straight line up by the object's height plus ``skills.lift_clearance_m`` (the object's
   bottom that far above the table);
5. a straight line at that height to above the drop point (a joint move between the two could
   swing the held object low or out of the workspace), open the gripper, a joint move home.
   The caller may give one drop point per arm (each on its own arm's side of the table).

The safety gate keeps every TCP sample inside the workspace, so the drop point is a table
point inside its footprint (its edge region, away from the cables), passed in by the caller.
Steps 2 and 4 are contact moves: the grasp may go below the free-move floor.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from app.backends.backend import ExecutionStatus, RobotBackend
from app.robot.kinematics import ARMS, FINGER_RANGE_M, YumiKinematics
from app.robot.robot_config import RobotConfig
from skills.sequence import (
    SequenceBuilder,
    SkillOutcome,
    SkillPlan,
    down_yaws,
    execute_plan,
    plan_with_preferred_arm,
)


class PickAndPlace:
    """Plans and runs declutter picks with the kinematics' current state as the start."""

    name = "pick and place"

    def __init__(
        self,
        kin: YumiKinematics,
        cfg: RobotConfig,
    ) -> None:
        self.kin = kin
        self.cfg = cfg
        self.clearance_m = cfg.skills.lift_clearance_m
        self.approach_z_m = cfg.free_floor_z_m + cfg.skills.approach_clearance_m
        self.lowest_grasp_z_m = cfg.contact_floor_z_m + cfg.skills.grasp_clearance_m

    def plan(
        self,
        center_xy_m: Sequence[float],
        short_side_angle_rad: float,
        height_m: float,
        drop_xy_m: Sequence[float] | Mapping[str, Sequence[float]],
        arm: str | None = None,
    ) -> SkillPlan:
        """The pick-and-place sequence (by ``arm``, or the preferred arm that can), or why
        not. ``short_side_angle_rad`` is the short side's direction from world x,
        counter-clockwise seen from above; ``drop_xy_m`` is one drop point for either arm, or
        one per arm (``{"left": ..., "right": ...}``)."""
        if not np.isfinite(height_m) or height_m <= 0.0:
            return SkillPlan.failure(
                self.name,
                ExecutionStatus.PRECONDITION_FAILURE,
                f"object height must be positive, got {height_m}",
            )
        centre = np.asarray(center_xy_m, dtype=float)[:2]
        if isinstance(drop_xy_m, Mapping):
            drops = {a: np.asarray(drop_xy_m[a], dtype=float)[:2] for a in ARMS}
        else:
            drops = dict.fromkeys(ARMS, np.asarray(drop_xy_m, dtype=float)[:2])
        table = self.cfg.table.surface_z_m
        grasp_z = max(table + 0.5 * height_m, self.lowest_grasp_z_m)
        above_z = max(table + height_m + self.clearance_m, self.approach_z_m)
        carry_z = max(grasp_z + height_m + self.clearance_m, self.approach_z_m)

        def build(b: SequenceBuilder, yaw_rad: float) -> None:
            b.gripper(FINGER_RANGE_M[1])
            b.approach([*centre, above_z], yaw_rad, "above the object")
            b.line_move([*centre, grasp_z], "down to the grasp", contact=True)
            b.gripper(0.0)
            b.line_move([*centre, carry_z], "lift", contact=True)
            b.line_move([*drops[b.arm], carry_z], "carry", contact=False)
            b.gripper(FINGER_RANGE_M[1])
            b.joint_move(self.kin.nominal(b.arm), "home")

        yaws = down_yaws(float(short_side_angle_rad))
        return plan_with_preferred_arm(self.kin, self.cfg, self.name, centre, yaws, build, arm)

    def execute(self, backend: RobotBackend, plan: SkillPlan) -> SkillOutcome:
        """Send ``plan`` through ``backend`` and wait for its end."""
        return execute_plan(backend, plan)
