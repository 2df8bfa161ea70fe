"""The tree's rules for what to act on: the attempt memory, the consistency check, and where a
decluttered object is put down."""

from __future__ import annotations

import dataclasses

import numpy as np

from app.perception.cable_distance import NoPlan
from app.perception.divergence import DivergenceKind, DivergencePoint
from app.perception.pipeline import perceive
from app.tree.action_choice import drop_point, is_consistent
from app.tree.episode_state import AttemptMemory, Primitive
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
    # The spot is inside the reachable workspace box, with the margin.
    x_m, y_m = AffineProjection().pixel_to_table(xy)
    ws, m = trace_cfg.robot.workspace, trace_cfg.tree.drop_margin_m
    assert ws.x_min_m + m - 1e-9 <= x_m <= ws.x_max_m - m + 1e-9
    assert ws.y_min_m + m - 1e-9 <= y_m <= ws.y_max_m - m + 1e-9


def test_no_drop_point_when_the_free_space_is_too_small(trace_cfg, steep_scene):
    result = perceive(steep_scene, trace_cfg.perception)
    huge = _Box(0, (480.0, 270.0), 900.0)
    assert (
        drop_point(result, huge, [huge], [], AffineProjection(), trace_cfg.robot, trace_cfg.tree)
        is None
    )
