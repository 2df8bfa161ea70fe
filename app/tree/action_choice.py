"""What a step acts on, when there is more than one candidate: the tree's stated rules.

**Declutter** (an object hides part of a cable): the objects that hide the most traces go
first (ties: the larger object). One declutter takes up to ``objects_per_declutter`` objects,
one per arm (the behaviour runs the two at once where the backend and the safety gate allow,
else one after the other: :mod:`behaviors.declutter`). An object is
grasped across its short side at its centre and dropped at the free spot of the reachable
workspace (``drop_margin_m`` inside the box) that lies farthest from every cable, hub and
other object (and at least ``drop_clearance_widths`` from them), found on the image alone, on
the half of the table of the arm that carries it (world y >= 0 for the left arm): a carry
across the table is a long straight line the arm often cannot follow, and it sweeps past the
other arm. Where an arm's half has no such spot, that arm carries to the other half's.

**Divergence points**, in this order:
1. the point that unblocks the most unresolved traces (those that pass within
   ``unblock_radius_widths`` of it);
2. then the one tried less often so far (a fresh place before a place tried already);
3. then clusters before tangential crossings (a spread cluster frees several crossings);
4. then the plan with more clearance for the gripper, then by position (deterministic).
A point is skipped when perception has no plan for it, when the same primitive ran within
``same_place_widths`` of it and changed nothing (or ran there ``attempts_per_place`` times),
or when its skill cannot be planned (no IK, refused by the safety gate); the first one left is
the step's action, and every skipped one is recorded with the reason.

**Explained** (:func:`is_explained`, on with the shipped ``explained_max_untraced_share``;
0 turns it off): the episode also ends, pairs resolved or not, when next to no cable in the
picture lies on no trace and no object hides a cable (but for objects no declutter could take
off earlier in the episode: no primitive will uncover what they hide), from the tree's
``explained_from_step`` on (the shipped 1: once the tree has acted once, so that the first
picture of cables as they were dropped is pushed or dilated at least once; the terminate
check applies it). A push or a dilation from such a step re-draws the answer more often
than it mends it, so ending there ends about as high or higher, after a fraction of the
primitives (README, "When to stop").

**Done** (:func:`is_consistent`): every connector in a resolved pair, no divergence point
left but contacts of resolved pairs, and those only once the pairing has come out the same
after a primitive ran on it (:class:`~app.tree.episode_state.AttemptMemory`'s confirmed
pairings): a pair that two traces made by swapping cables at a contact should change when the
cables there are moved (contacts are off in the shipped config: measured, it did not pay).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from app.perception.cable_distance import NoPlan
from app.perception.dilation_plan import DilationPlan
from app.perception.divergence import DivergenceKind, DivergencePoint
from app.perception.objects import SceneObject
from app.perception.pipeline import PerceptionResult
from app.perception.push_plan import PushPlan
from app.robot.kinematics import ARMS, FINGER_RANGE_M
from app.robot.robot_config import RobotConfig
from app.tree.episode_state import (
    ActionChoice,
    AttemptMemory,
    DeclutterTarget,
    Primitive,
    Refusal,
    full_pairing,
)
from app.tree.tree_config import TreeConfig
from skills.cluster_dilation import ClusterDilation
from skills.divergence_push import DivergencePush
from skills.pick_and_place import PickAndPlace
from skills.projection import TableProjection
from skills.sequence import SkillPlan

log = logging.getLogger(__name__)

#: An object must be this much narrower than the open gripper (both fingers) to be grasped.
_GRASP_MARGIN_M = 0.004


@dataclass(frozen=True)
class _Candidate:
    point: DivergencePoint
    plan: PushPlan | DilationPlan
    primitive: Primitive
    unblocks: int
    tried: int
    clearance_px: float

    @property
    def order(self) -> tuple:
        return (
            -self.unblocks,
            self.tried,
            # clusters before tangential crossings (by the point's kind: a tangential point
            # dilated because no push fits it keeps its place among the pushes)
            0 if self.point.kind is DivergenceKind.CLUSTER else 1,
            -self.clearance_px,
            self.point.xy[1],
            self.point.xy[0],
        )


def _xy(p: Sequence[float]) -> tuple[float, float]:
    return float(p[0]), float(p[1])


def unresolved_traces(result: PerceptionResult) -> list:
    """The traces whose start connector is in no resolved pair."""
    paired = result.paired_connectors
    return [t for t in result.traces if t.start_connector not in paired]


def is_consistent(
    result: PerceptionResult, confirmed: Collection[frozenset[frozenset[int]]] = ()
) -> tuple[bool, str]:
    """Whether every cable is traced from connector to connector with consistent pairs (every
    connector in a resolved pair, no divergence point left, and, where hubs were found, each
    pair joining two different hubs), and a sentence saying so or what is left. Contacts of
    resolved pairs (where two traces may have swapped cables and still met) may be left when
    the pairing is in ``confirmed``: it came out the same after a primitive ran on them."""
    n = len(result.connectors)
    if n == 0:
        return False, "no connector found in the image"
    unpaired = n - len(result.paired_connectors)
    if unpaired:
        return False, f"{unpaired} of {n} connectors not in a resolved pair"
    points = sum(not d.at_contact for d in result.divergence_points)
    if points:
        return False, f"{points} divergence point(s) left"
    hub_of = {c.id: c.hub for c in result.connectors}
    for cab in result.cables:
        a, b = cab.connectors
        if hub_of.get(a) is not None and hub_of.get(a) == hub_of.get(b):
            return False, f"cable {cab.id} joins two connectors of the same hub"
    contacts = len(result.divergence_points)
    if contacts and full_pairing(result) not in confirmed:
        return False, (
            f"every pair resolved, {contacts} contact(s) of resolved cables not tried yet "
            "(two traces may have swapped cables there and met)"
        )
    if contacts:
        return True, (
            f"every pair resolved and consistent ({n // 2} cables), the same after a "
            "primitive at their contacts"
        )
    return True, f"every pair resolved and consistent ({n // 2} cables)"


def is_explained(
    result: PerceptionResult,
    max_untraced_share: float,
    untakeable_xy: Sequence[tuple[float, float]] = (),
    place_px: float = 0.0,
) -> tuple[bool, str]:
    """Whether the traces explain the picture: at most ``max_untraced_share`` of its cable on
    no trace (:mod:`app.perception.untraced`) and no object hiding a cable, with connectors
    found; and a sentence saying so or why not. (0 turns the rule off.) An object within
    ``place_px`` of one of ``untakeable_xy`` (objects no declutter could take off earlier in
    the episode) does not count: no primitive will uncover what it hides."""
    n = len(result.connectors)
    if max_untraced_share <= 0.0:
        return False, "the explained-picture rule is off"
    if n == 0:
        return False, "no connector found in the image"
    # An object a cable runs under hides some of the picture's cable, traced or not.
    hiding = [o for o in result.objects if o.hides_any_cable]
    stuck = [
        o for o in hiding if any(math.dist(o.centre_xy, xy) <= place_px for xy in untakeable_xy)
    ]
    if len(hiding) > len(stuck):
        return False, f"{len(hiding) - len(stuck)} object(s) hide a cable"
    share = result.untraced.share
    if share > max_untraced_share:
        return False, f"{share:.1%} of the picture's cable lies on no trace"
    unpaired = n - len(result.paired_connectors)
    left = f"; {len(stuck)} object(s) hide a cable and cannot be taken off" if stuck else ""
    return True, (
        f"the traces explain the picture ({share:.1%} of its cable on no trace); "
        f"{unpaired} of {n} connectors not in a resolved pair{left}"
    )


def _candidates(
    result: PerceptionResult, memory: AttemptMemory, cfg: TreeConfig
) -> tuple[list[_Candidate], list[Refusal]]:
    width = max(result.cable_width_px, 1.0)
    radius = cfg.unblock_radius_widths * width
    place = cfg.same_place_widths * width
    open_traces = unresolved_traces(result)
    candidates: list[_Candidate] = []
    refusals: list[Refusal] = []
    for point, plan in zip(result.divergence_points, result.plans, strict=True):
        # the plan says which primitive (a tangential point where no push fits may have a
        # dilation, plans.dilation_where_no_push); without one, the point's kind does
        dilates = isinstance(plan, DilationPlan) or (
            isinstance(plan, NoPlan) and point.kind is DivergenceKind.CLUSTER
        )
        primitive = Primitive.DILATION if dilates else Primitive.PUSH
        xy = _xy(point.xy)
        if isinstance(plan, NoPlan):
            refusals.append(Refusal(primitive, xy, f"no plan in the image: {plan.reason}"))
            continue
        why_not = memory.why_not_again(primitive, xy, place, cfg.attempts_per_place)
        if why_not is not None:
            refusals.append(Refusal(primitive, xy, why_not))
            continue
        d = np.asarray(xy)
        unblocks = sum(
            len(t.path) > 0 and float(np.min(np.linalg.norm(t.path - d, axis=1))) <= radius
            for t in open_traces
        )
        tried = len(memory.near(primitive, xy, place))
        clearance = plan.clearance_px if isinstance(plan, DilationPlan) else plan.start_clearance_px
        candidates.append(_Candidate(point, plan, primitive, unblocks, tried, clearance))
    candidates.sort(key=lambda c: c.order)
    return candidates, refusals


def choose_divergence_action(
    result: PerceptionResult,
    memory: AttemptMemory,
    cfg: TreeConfig,
    push: DivergencePush,
    dilation: ClusterDilation,
    projection: TableProjection,
) -> tuple[ActionChoice | None, tuple[Refusal, ...]]:
    """The first divergence point, in the module's order, whose skill plans; with every
    candidate refused on the way (all of them when none plans)."""
    candidates, refusals = _candidates(result, memory, cfg)
    for c in candidates:
        xy = _xy(c.point.xy)
        if isinstance(c.plan, PushPlan):
            skill_plan = push.plan(c.plan, projection)
        else:
            skill_plan = dilation.plan(c.plan, projection)
        if not skill_plan.ok:
            message = f"{skill_plan.outcome.status.value}: {skill_plan.outcome.message}"
            refusals.append(Refusal(c.primitive, xy, message))
            continue
        a, b = c.point.traces
        why = (
            f"{c.point.kind.value} point of traces {a} and {b} (density {c.point.density}): "
            f"unblocks {c.unblocks} unresolved trace(s)"
            + (f", tried {c.tried} time(s) here before" if c.tried else "")
            + (
                "; no push fits there, a dilation instead"
                if c.point.kind is DivergenceKind.TANGENTIAL and c.primitive is Primitive.DILATION
                else ""
            )
        )
        return ActionChoice(c.primitive, xy, why, skill_plan, tuple(refusals)), tuple(refusals)
    return None, tuple(refusals)


def _obstacles(
    result: PerceptionResult, objects: Sequence[SceneObject], skip: set[int]
) -> tuple[np.ndarray, float]:
    """Working-scale obstacle mask (cables, hubs, objects not in ``skip``) and its scale."""
    seg = result.segmentation
    scale = seg.scale if seg.mask.size else 1.0
    if seg.mask.size:
        blocked = seg.mask.astype(np.uint8).copy()
    else:
        blocked = np.zeros(
            (max(1, round(result.height * scale)), max(1, round(result.width * scale))), np.uint8
        )
    for hub in result.hubs:
        x0, y0, x1, y1 = (v * scale for v in hub.box)
        cv2.rectangle(blocked, (int(x0), int(y0)), (int(np.ceil(x1)), int(np.ceil(y1))), 1, -1)
    for obj in objects:
        if obj.id in skip:
            continue
        poly = np.round((np.asarray(obj.polygon) + 0.5) * scale - 0.5).astype(np.int32)
        cv2.fillPoly(blocked, [poly], 1)
    return blocked, scale


def drop_point(
    result: PerceptionResult,
    obj: SceneObject,
    objects: Sequence[SceneObject],
    taken: Sequence[tuple[tuple[float, float], float]],
    projection: TableProjection,
    robot_cfg: RobotConfig,
    cfg: TreeConfig,
    arm: str | None = None,
) -> tuple[float, float] | None:
    """Where to put ``obj`` down (image pixels): the reachable free spot farthest from every
    cable, hub and other object, at least the clearance away, on ``arm``'s half of the table
    (world y >= 0 for the left arm, <= 0 for the right) or, with ``arm`` None, anywhere;
    ``taken`` are (centre, radius) of drops already chosen this step. None when there is no
    such spot."""
    if arm is not None and arm not in ARMS:
        raise ValueError(f"arm must be one of {ARMS}, got {arm!r}")
    return _drop_spots(result, obj, objects, taken, projection, robot_cfg, cfg)[arm]


def _drop_spots(
    result: PerceptionResult,
    obj: SceneObject,
    objects: Sequence[SceneObject],
    taken: Sequence[tuple[tuple[float, float], float]],
    projection: TableProjection,
    robot_cfg: RobotConfig,
    cfg: TreeConfig,
) -> dict[str | None, tuple[float, float] | None]:
    """:func:`drop_point` for each arm's half and for anywhere (key None), from one map of
    the free space and one pass over the drop grid."""
    blocked, scale = _obstacles(result, objects, skip={obj.id})
    for (x, y), r in taken:
        cv2.circle(blocked, (round(x * scale), round(y * scale)), round(r * scale), 1, -1)
    free = cv2.distanceTransform((blocked == 0).astype(np.uint8), cv2.DIST_L2, 5) / scale
    radius = _footprint_radius_px(obj)
    need = radius + cfg.drop_clearance_widths * max(result.cable_width_px, 1.0)
    ws = robot_cfg.workspace
    best: dict[str | None, tuple[float, tuple[float, float]] | None] = dict.fromkeys((None, *ARMS))
    m = cfg.drop_margin_m
    xs = np.arange(ws.x_min_m + m, ws.x_max_m - m + 1e-9, cfg.drop_grid_m)
    ys = np.arange(ws.y_min_m + m, ws.y_max_m - m + 1e-9, cfg.drop_grid_m)
    grid = np.array([(x, y) for x in xs for y in ys]).reshape(-1, 2)
    # the grid points at least the margin inside the footprint, all in one pass
    inside = grid[ws.inside_depth_m(grid) >= m - 1e-12] if len(grid) else grid
    for x_m, y_m in inside:
        u, v = projection.table_to_pixel(float(x_m), float(y_m))
        if not (radius <= u <= result.width - 1 - radius):
            continue
        if not (radius <= v <= result.height - 1 - radius):
            continue
        wy = min(free.shape[0] - 1, max(0, round(v * scale)))
        wx = min(free.shape[1] - 1, max(0, round(u * scale)))
        room = float(free[wy, wx])
        if room < need:
            continue
        halves = [k for k, keep in (("left", y_m >= 0.0), ("right", y_m <= 0.0)) if keep]
        for key in (None, *halves):
            kept = best[key]
            if kept is None or room > kept[0]:
                best[key] = (room, (u, v))
    return {key: None if kept is None else kept[1] for key, kept in best.items()}


def _footprint_radius_px(obj: SceneObject) -> float:
    """Half the diagonal of ``obj``'s outline: the circle it covers however it is turned."""
    return 0.5 * float(np.hypot(obj.short_side_px, obj.long_side_px))


def _short_side_m(projection: TableProjection, obj: SceneObject) -> float:
    """The length of an object's short side on the table, metres."""
    c = np.asarray(obj.centre_xy, dtype=float)
    half = 0.5 * obj.short_side_px * np.asarray(obj.short_axis, dtype=float)
    a = np.asarray(projection.pixel_to_table(c - half))
    b = np.asarray(projection.pixel_to_table(c + half))
    return float(np.linalg.norm(b - a))


def declutter_targets(
    result: PerceptionResult,
    occluding: Sequence[SceneObject],
    projection: TableProjection,
    robot_cfg: RobotConfig,
    cfg: TreeConfig,
) -> tuple[list[DeclutterTarget], list[Refusal]]:
    """The occluding objects in the order they are taken, each with its drop point, and the
    ones that cannot be taken (too wide for the gripper, nowhere to put them)."""
    order = sorted(occluding, key=lambda o: (-len(o.occludes), -o.area_px, o.id))
    targets: list[DeclutterTarget] = []
    refusals: list[Refusal] = []
    taken: list[tuple[tuple[float, float], float]] = []
    opening = 2.0 * FINGER_RANGE_M[1]
    for obj in order:
        xy = _xy(obj.centre_xy)
        width_m = _short_side_m(projection, obj)
        if width_m > opening - _GRASP_MARGIN_M:
            refusals.append(
                Refusal(
                    Primitive.DECLUTTER,
                    xy,
                    f"object {obj.id} is {1000 * width_m:.0f} mm across its short side: the "
                    f"open gripper spans {1000 * opening:.0f} mm",
                )
            )
            continue
        x_m, y_m = projection.pixel_to_table(xy)
        beyond = robot_cfg.workspace.outside_text(f"object {obj.id}", x_m, y_m)
        if beyond is not None:
            refusals.append(Refusal(Primitive.DECLUTTER, xy, beyond))
            continue
        drops = _drop_spots(result, obj, result.objects, taken, projection, robot_cfg, cfg)
        if drops["left"] is None and drops["right"] is None:
            refusals.append(
                Refusal(Primitive.DECLUTTER, xy, f"no free spot to put object {obj.id} down")
            )
            continue
        radius = _footprint_radius_px(obj)
        taken.extend((drops[a], radius) for a in ARMS if drops[a] is not None)
        targets.append(
            DeclutterTarget(
                obj.id,
                xy,
                _xy(obj.short_axis),
                obj.short_side_px,
                drops["left"],
                drops["right"],
                tuple(obj.occludes),
            )
        )
    return targets, refusals


def plan_declutter(
    target: DeclutterTarget,
    pick: PickAndPlace,
    projection: TableProjection,
    object_height_m: float,
    arm: str | None = None,
) -> SkillPlan:
    """The pick-and-place of ``target`` (by ``arm``, or the preferred arm that can)."""
    centre = projection.pixel_to_table(target.centre_xy)
    c = np.asarray(target.centre_xy)
    tip = projection.pixel_to_table(c + 10.0 * np.asarray(target.short_axis))
    angle = float(np.arctan2(tip[1] - centre[1], tip[0] - centre[0]))
    drops = {a: projection.pixel_to_table(target.drop_for(a)) for a in ARMS}
    return pick.plan(centre, angle, object_height_m, drops, arm=arm)


def choose_declutter(
    result: PerceptionResult,
    occluding: Sequence[SceneObject],
    memory: AttemptMemory,
    pick: PickAndPlace,
    projection: TableProjection,
    robot_cfg: RobotConfig,
    cfg: TreeConfig,
) -> tuple[ActionChoice | None, tuple[Refusal, ...]]:
    """The declutter of this step: the first occluding object whose pick-and-place plans,
    and up to ``objects_per_declutter - 1`` more for the other arm (planned when their turn
    comes); with the objects refused on the way."""
    targets, refusals = declutter_targets(result, occluding, projection, robot_cfg, cfg)
    place = cfg.same_place_widths * max(result.cable_width_px, 1.0)
    height = robot_cfg.skills.declutter_object_height_m
    for i, target in enumerate(targets):
        why_not = memory.why_not_again(
            Primitive.DECLUTTER, target.centre_xy, place, cfg.attempts_per_place
        )
        if why_not is not None:
            refusals.append(Refusal(Primitive.DECLUTTER, target.centre_xy, why_not))
            continue
        plan = plan_declutter(target, pick, projection, height)
        if not plan.ok:
            message = f"{plan.outcome.status.value}: {plan.outcome.message}"
            refusals.append(Refusal(Primitive.DECLUTTER, target.centre_xy, message))
            continue
        more = tuple(targets[i + 1 : i + cfg.objects_per_declutter])
        hides = ", ".join(str(t) for t in target.occludes) or "none"
        why = f"object {target.object_id} hides part of trace(s) {hides}"
        choice = ActionChoice(
            Primitive.DECLUTTER, target.centre_xy, why, plan, tuple(refusals), more
        )
        return choice, tuple(refusals)
    return None, tuple(refusals)
