"""The tree's rules for what to act on: the attempt memory, the consistency check, and where a
decluttered object is put down."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.perception.cable_distance import NoPlan
from app.perception.dilation_plan import DilationPlan
from app.perception.divergence import DivergenceKind, DivergencePoint
from app.perception.objects import SceneObject
from app.perception.pipeline import perceive
from app.tree.action_choice import (
    choose_divergence_action,
    declutter_targets,
    drop_point,
    is_consistent,
    plan_declutter,
)
from app.tree.episode_state import AttemptMemory, DeclutterTarget, Primitive
from skills.cluster_dilation import ClusterDilation
from skills.divergence_push import DivergencePush
from skills.pick_and_place import PickAndPlace
from tests.skills.conftest import AffineProjection


def test_the_memory_refuses_a_place_where_the_last_try_changed_nothing(trace_cfg, shallow_scene):
    result = perceive(shallow_scene, trace_cfg.perception)
    memory = AttemptMemory()
    memory.observe(result)
    memory.record(Primitive.PUSH, (100.0, 100.0), step=0, ok=True)
    assert memory.why_not_again(Primitive.PUSH, (105.0, 100.0), 20.0, 3) is None
    memory.observe(result)  # the same traces again: the push changed nothing
    assert "changed nothing" in memory.why_not_again(Primitive.PUSH, (105.0, 100.0), 20.0, 3)
    # Elsewhere, or another primitive at the same place, is still allowed.
    assert memory.why_not_again(Primitive.PUSH, (300.0, 100.0), 20.0, 3) is None
    assert memory.why_not_again(Primitive.DILATION, (105.0, 100.0), 20.0, 3) is None


def test_the_memory_limits_attempts_at_one_place_even_when_each_changed_something(
    trace_cfg, shallow_scene, steep_scene
):
    a = perceive(shallow_scene, trace_cfg.perception)
    b = perceive(steep_scene, trace_cfg.perception)
    memory = AttemptMemory()
    memory.observe(a)
    for step, result in enumerate((b, a)):
        memory.record(Primitive.PUSH, (50.0, 50.0), step=step, ok=True)
        memory.observe(result)
    assert all(attempt.changed for attempt in memory.attempts)
    assert "2 times" in memory.why_not_again(Primitive.PUSH, (50.0, 50.0), 10.0, 2)


def test_consistency_needs_every_connector_paired(trace_cfg, steep_scene, shallow_scene):
    done, why = is_consistent(perceive(steep_scene, trace_cfg.perception))
    assert done, why
    done, why = is_consistent(perceive(shallow_scene, trace_cfg.perception))
    assert not done and why


def _with_a_contact(result):
    """``result`` with one contact of its resolved pairs left (its plan does not matter)."""
    contact = DivergencePoint((200.0, 200.0), DivergenceKind.TANGENTIAL, 2, (0, 2), True)
    return dataclasses.replace(
        result, divergence_points=(contact,), plans=(NoPlan("test", (200.0, 200.0)),)
    )


def _swapped(result):
    """``result`` with the far connectors of its first two resolved pairs exchanged."""
    a, b, *rest = result.cables
    a2 = dataclasses.replace(a, connectors=(a.connectors[0], b.connectors[1]))
    b2 = dataclasses.replace(b, connectors=(b.connectors[0], a.connectors[1]))
    return dataclasses.replace(result, cables=(a2, b2, *rest))


def test_a_pairing_with_contacts_is_done_once_it_survives_a_primitive(trace_cfg, steep_scene):
    result = _with_a_contact(perceive(steep_scene, trace_cfg.perception))
    assert all(c.resolved for c in result.cables) and len(result.cables) >= 2
    done, why = is_consistent(result)
    assert not done and "contact" in why
    memory = AttemptMemory()
    memory.observe(result)
    memory.observe(result)  # seen twice, but nothing ran in between: not confirmed
    assert not is_consistent(result, memory.confirmed)[0]
    # A push at the contact, and the pairs come out otherwise: the new pairing is untested.
    memory.record(Primitive.PUSH, (200.0, 200.0), step=0, ok=True)
    swapped = _swapped(result)
    memory.observe(swapped)
    assert not is_consistent(swapped, memory.confirmed)[0]
    # Another push, and the same pairs again: confirmed.
    memory.record(Primitive.PUSH, (200.0, 200.0), step=1, ok=True)
    memory.observe(swapped)
    done, why = is_consistent(swapped, memory.confirmed)
    assert done and "the same after a primitive" in why
    assert not is_consistent(result, memory.confirmed)[0]


class _Box:
    """An object as perception reports it (only what drop_point reads)."""

    def __init__(self, oid, centre, side):
        self.id = oid
        self.centre_xy = centre
        self.short_side_px = self.long_side_px = side
        cx, cy = centre
        h = side / 2
        self.polygon = np.array(
            [[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]]
        )


def test_a_dropped_object_goes_to_free_space_clear_of_cables_and_hubs(trace_cfg, steep_scene):
    result = perceive(steep_scene, trace_cfg.perception)
    obj = _Box(0, (480.0, 270.0), 60.0)
    other = _Box(1, (150.0, 480.0), 60.0)
    xy = drop_point(
        result, obj, [obj, other], [], AffineProjection(), trace_cfg.robot, trace_cfg.tree
    )
    assert xy is not None
    seg = result.segmentation
    ys, xs = np.nonzero(seg.mask)
    cables = seg.to_image(np.stack([xs, ys], axis=1).astype(float))
    need = 30.0 * np.sqrt(2) + trace_cfg.tree.drop_clearance_widths * result.cable_width_px
    assert np.min(np.linalg.norm(cables - np.array(xy), axis=1)) >= need - 2.0
    for hub in result.hubs:
        x0, y0, x1, y1 = hub.box
        gap = np.hypot(max(x0 - xy[0], 0, xy[0] - x1), max(y0 - xy[1], 0, xy[1] - y1))
        assert gap >= need - 2.0
    assert np.hypot(xy[0] - 150.0, xy[1] - 480.0) >= need + 30.0 - 2.0
    # The spot is inside the reachable workspace, with the margin.
    x_m, y_m = AffineProjection().pixel_to_table(xy)
    ws, m = trace_cfg.robot.workspace, trace_cfg.tree.drop_margin_m
    assert ws.inside_depth_m(np.array([[x_m, y_m]]))[0] >= m - 1e-9


def test_no_drop_point_when_the_free_space_is_too_small(trace_cfg, steep_scene):
    result = perceive(steep_scene, trace_cfg.perception)
    huge = _Box(0, (480.0, 270.0), 900.0)
    assert (
        drop_point(result, huge, [huge], [], AffineProjection(), trace_cfg.robot, trace_cfg.tree)
        is None
    )


#: The hand-made scenes' middle column over the table's centre line (world y = 0), so that
#: half of each image lies on either arm's side.
_CENTRED = AffineProjection(origin=(0.55, 0.24))


def _clearance(result, xy) -> float:
    """Distance (pixels) from ``xy`` to the nearest cable pixel of ``result``."""
    seg = result.segmentation
    ys, xs = np.nonzero(seg.mask)
    cables = seg.to_image(np.stack([xs, ys], axis=1).astype(float))
    return float(np.min(np.linalg.norm(cables - np.asarray(xy), axis=1)))


def test_each_arm_puts_an_object_down_on_its_own_half_of_the_table(trace_cfg, steep_scene):
    result = perceive(steep_scene, trace_cfg.perception)
    obj = _Box(0, (480.0, 270.0), 60.0)
    need = 30.0 * np.sqrt(2) + trace_cfg.tree.drop_clearance_widths * result.cable_width_px
    drops = {}
    for arm, side in (("left", 1.0), ("right", -1.0)):
        xy = drop_point(result, obj, [obj], [], _CENTRED, trace_cfg.robot, trace_cfg.tree, arm)
        assert xy is not None, arm
        assert side * _CENTRED.pixel_to_table(xy)[1] >= 0.0, (arm, xy)
        assert _clearance(result, xy) >= need - 2.0
        drops[arm] = xy
    # Anywhere on the table, the best of the two halves.
    anywhere = drop_point(result, obj, [obj], [], _CENTRED, trace_cfg.robot, trace_cfg.tree)
    assert anywhere in drops.values()
    with pytest.raises(ValueError, match="arm"):
        drop_point(result, obj, [obj], [], _CENTRED, trace_cfg.robot, trace_cfg.tree, "middle")


def _object(oid: int, centre: tuple[float, float], side: float) -> SceneObject:
    box = _Box(oid, centre, side)
    return SceneObject(
        oid, box.polygon, centre, (1.0, 0.0), side, side, side * side, occludes=(oid,)
    )


@pytest.mark.parametrize(
    ("centre", "arm", "side"), [((300.0, 120.0), "left", 1.0), ((660.0, 420.0), "right", -1.0)]
)
def test_a_decluttered_object_stays_on_the_side_of_the_arm_that_carries_it(
    trace_cfg, steep_scene, kin, centre, arm, side
):
    """The carry is a straight line at the lift height: across the table it is long and
    sweeps past the other arm, so each arm puts its object down on its own half."""
    result = perceive(steep_scene, trace_cfg.perception)
    obj = _object(0, centre, 40.0)
    result = dataclasses.replace(result, objects=(obj,))
    targets, refusals = declutter_targets(result, [obj], _CENTRED, trace_cfg.robot, trace_cfg.tree)
    assert refusals == [] and len(targets) == 1
    plan = plan_declutter(targets[0], PickAndPlace(kin, trace_cfg.robot), _CENTRED, 0.04)
    assert plan.ok, plan.outcome.message
    assert plan.arm == arm
    released = kin.tcp_pose(arm, plan.trajectories[3].goal).position
    assert side * released[1] >= 0.0, released
    np.testing.assert_allclose(
        released[:2], _CENTRED.pixel_to_table(targets[0].drop_for(arm)), atol=1e-3
    )


def test_an_arm_whose_half_has_no_room_uses_the_other_half():
    target = DeclutterTarget(0, (10.0, 10.0), (1.0, 0.0), 20.0, None, (400.0, 300.0), (0,))
    assert target.drop_for("left") == target.drop_for("right") == (400.0, 300.0)
    with pytest.raises(ValueError, match="drop point"):
        DeclutterTarget(0, (10.0, 10.0), (1.0, 0.0), 20.0, None, None, (0,))


def test_an_object_beyond_the_workspace_is_refused_with_where_it_lies(trace_cfg, steep_scene):
    """The table runs on beyond the workspace both arms reach: an object there is refused
    with its place, not planned and refused by the gate."""
    far = AffineProjection(origin=(0.70, 0.24))  # image rows 0-100: beyond x = 0.65 m
    result = perceive(steep_scene, trace_cfg.perception)
    beyond, inside = _object(0, (480.0, 40.0), 40.0), _object(1, (300.0, 480.0), 40.0)
    result = dataclasses.replace(result, objects=(beyond, inside))
    targets, refusals = declutter_targets(
        result, [beyond, inside], far, trace_cfg.robot, trace_cfg.tree
    )
    assert [t.object_id for t in targets] == [1]
    assert len(refusals) == 1 and "object 0 lies at (0.680, " in refusals[0].why_not
    assert "outside the workspace (x [0.15, 0.65], y [-0.50, 0.50] m, less the corners beyond" in (
        refusals[0].why_not
    )


def test_a_tangential_point_with_a_dilation_plan_is_dilated_and_says_why(
    trace_cfg, steep_scene, kin
):
    """Where no push fits a tangential point (``plans.dilation_where_no_push``), its plan is a
    dilation: the choice runs a Cluster Dilation there and its reason says so."""
    result = perceive(steep_scene, trace_cfg.perception)
    point = DivergencePoint((300.0, 200.0), DivergenceKind.TANGENTIAL, 2, (0, 1))
    plan = DilationPlan((300.0, 200.0), (305.0, 206.0), 20.0, 400.0, 10.0, 7.8)
    result = dataclasses.replace(result, divergence_points=(point,), plans=(plan,))
    robot = trace_cfg.robot
    choice, refusals = choose_divergence_action(
        result,
        AttemptMemory(),
        trace_cfg.tree,
        DivergencePush(kin, robot),
        ClusterDilation(kin, robot),
        AffineProjection(),
    )
    assert refusals == () and choice is not None
    assert choice.primitive is Primitive.DILATION and choice.plan.skill == "cluster dilation"
    assert choice.why.startswith("tangential point of traces 0 and 1")
    assert choice.why.endswith("; no push fits there, a dilation instead")
