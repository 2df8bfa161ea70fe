"""One entry point from a divergence point to the motion plan that resolves it (image pixels).

A tangential crossing gets a Divergence Push (:mod:`app.perception.push_plan`), a cable
cluster a Cluster Dilation (:mod:`app.perception.dilation_plan`); either may be a
:class:`NoPlan` with its reason. With ``plans.dilation_where_no_push``, a tangential point
where no push can be planned gets a dilation there instead, when one fits. The Cable
Distance Transform they share is computed once per image with
:func:`app.perception.cable_distance.cable_distance`, with the distance to the hubs and
their plugs (:func:`~app.perception.cable_distance.with_hub_distance`): a dilation's p*
keeps ``hub_clearance_widths`` from them (the open fingers' reach), and a push whose path
comes within d_safe (the gripper's width) of them is refused.
"""

from __future__ import annotations

from collections.abc import Sequence

from app.config import PlanConfig
from app.perception.cable_distance import CableDistance, NoPlan
from app.perception.dilation_plan import DilationPlan, plan_dilation
from app.perception.divergence import DivergenceKind, DivergencePoint
from app.perception.push_plan import PushPlan, plan_push
from app.perception.types import Trace

MotionPlan = PushPlan | DilationPlan | NoPlan

__all__ = ["DilationPlan", "MotionPlan", "NoPlan", "PushPlan", "plan_for"]


def plan_for(
    point: DivergencePoint,
    traces: Sequence[Trace],
    cdt: CableDistance,
    width_px: float,
    cfg: PlanConfig,
) -> MotionPlan:
    """The plan for one divergence point, chosen by its kind; ``traces`` are the traces that
    ``point.traces`` indexes, ``width_px`` the measured cable width (image pixels)."""
    if point.kind is DivergenceKind.CLUSTER:
        return plan_dilation(point.xy, cdt, width_px, cfg)
    i, j = point.traces
    if not (0 <= i < len(traces) and 0 <= j < len(traces)):
        return NoPlan(f"the point names traces {i} and {j}, of {len(traces)}", point.xy)
    plan = plan_push(point.xy, traces[i].path, traces[j].path, cdt, width_px, cfg)
    d_safe = cfg.gripper_clearance_widths * width_px
    if isinstance(plan, PushPlan) and float(cdt.hub_distance(plan.path).min()) < d_safe:
        plan = NoPlan(
            f"the push passes within {d_safe:.0f} px (the gripper's width) of a hub or its "
            "plugs: the gripper would hit the hub or shove cables onto the plugs",
            point.xy,
        )
    if isinstance(plan, NoPlan) and cfg.dilation_where_no_push:
        spread = plan_dilation(point.xy, cdt, width_px, cfg)
        if isinstance(spread, DilationPlan):
            return spread
        return NoPlan(f"{plan.reason}; nor a dilation: {spread.reason}", point.xy)
    return plan
