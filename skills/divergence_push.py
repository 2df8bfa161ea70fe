"""Divergence Push: slide the closed gripper through a divergence point to part two cables.

From a :class:`~app.perception.push_plan.PushPlan` (image pixels) the skill maps the start,
the through-point d and the end onto the table and plans, for the arm of its choice:

1. close the gripper;
2. a joint move to above the start, at the approach height (the free-move floor plus
   ``skills.approach_clearance_m`` in robot.yaml);
3. a straight line down to the push height (the contact floor plus ``skills.push_clearance_m``: a
   little above the lowest a contact move may go, below the cables' middle);
4. at the push height through d to the end (the push): one straight line each way when the plan
   is straight, else straight lines between points of the plan's ridge-following path about
   ``skills.ridge_waypoint_m`` apart, so that the gripper keeps to the ridge as the plan does;
5. a straight line up to the approach height above the end;
6. a joint move home.

Steps 3 to 5 are contact moves (the gate lets them below the free-move floor, never below the
push height). The gripper is pointed down with its fingers' opening direction (the TCP's x
axis) across the push: the closed fingers then lead with their narrow edge, which enters the
wedge between the cables where it is narrowest, and press each cable sideways with the flat
outer face of one finger, the two cables parted symmetrically. The yaw half a turn away grips
alike and is tried when the first fails.
"""

from __future__ import annotations

import numpy as np

from app.backends.backend import ExecutionStatus, RobotBackend
from app.perception.push_plan import PushPlan
from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig
from skills.projection import TableProjection, to_table
from skills.sequence import (
    SequenceBuilder,
    SkillOutcome,
    SkillPlan,
    down_yaws,
    execute_plan,
    outside_workspace,
    plan_with_preferred_arm,
)

#: A push shorter than this on the table has no direction.
_MIN_PUSH_M = 1e-3


def _waypoints(points: np.ndarray, spacing_m: float) -> list[np.ndarray]:
    """Points of the polyline ``points`` (table metres) about ``spacing_m`` apart, without its
    first point and always with its last."""
    kept: list[np.ndarray] = []
    last = points[0]
    for p in points[1:-1]:
        if np.linalg.norm(p - last) >= spacing_m:
            kept.append(p)
            last = p
    kept.append(points[-1])
    return kept


class DivergencePush:
    """Plans and runs Divergence Pushes with the kinematics' current state as the start."""

    name = "divergence push"

    def __init__(
        self,
        kin: YumiKinematics,
        cfg: RobotConfig,
    ) -> None:
        self.kin = kin
        self.cfg = cfg
        self.ridge_waypoint_m = cfg.skills.ridge_waypoint_m
        self.push_z_m = cfg.contact_floor_z_m + cfg.skills.push_clearance_m
        self.approach_z_m = cfg.free_floor_z_m + cfg.skills.approach_clearance_m

    def plan(
        self, push: PushPlan, projection: TableProjection, arm: str | None = None
    ) -> SkillPlan:
        """The push's full sequence (by ``arm``, or the preferred arm that can), or why not."""
        start = to_table(projection, push.start_xy)
        through = to_table(projection, push.through_xy)
        end = to_table(projection, push.end_xy)
        heading = end - through if np.linalg.norm(end - through) >= _MIN_PUSH_M else end - start
        if np.linalg.norm(heading) < _MIN_PUSH_M:
            return SkillPlan.failure(
                self.name,
                ExecutionStatus.PRECONDITION_FAILURE,
                "the push is shorter than 1 mm on the table: it has no direction",
            )
        yaw = float(np.arctan2(heading[1], heading[0])) + np.pi / 2
        if push.follows_ridge:
            on_table = np.array([to_table(projection, p) for p in push.path])
            k = push.through_index
            approach = _waypoints(on_table[: k + 1], self.ridge_waypoint_m)
            beyond = _waypoints(on_table[k:], self.ridge_waypoint_m)
        else:
            approach, beyond = [through], [end]
        out_of_reach = outside_workspace(
            self.cfg,
            self.name,
            [("the push's start", start), ("the divergence point", through)]
            + [("the push's path", xy) for xy in approach + beyond]
            + [("the push's end", end)],
        )
        if out_of_reach is not None:
            return out_of_reach

        def build(b: SequenceBuilder, yaw_rad: float) -> None:
            b.gripper(0.0)
            above_start = [*start, self.approach_z_m]
            b.approach(above_start, yaw_rad, "above the start")
            b.line_move([*start, self.push_z_m], "down to the push height", contact=True)
            for xy in approach:
                b.line_move([*xy, self.push_z_m], "push to the divergence point", contact=True)
            for xy in beyond:
                b.line_move([*xy, self.push_z_m], "push beyond it", contact=True)
            b.line_move([*end, self.approach_z_m], "lift", contact=True)
            b.joint_move(self.kin.nominal(b.arm), "home")

        return plan_with_preferred_arm(
            self.kin, self.cfg, self.name, through, down_yaws(yaw), build, arm
        )

    def execute(self, backend: RobotBackend, plan: SkillPlan) -> SkillOutcome:
        """Send ``plan`` through ``backend`` and wait for its end."""
        return execute_plan(backend, plan)
