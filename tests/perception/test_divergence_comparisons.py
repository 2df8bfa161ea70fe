"""Which comparison marks an unresolved trace's divergence point: hand-made traces (image
pixels, one point every 3 px like the tracer's), so that each rule of
app/perception/divergence.py is seen on its own."""

from __future__ import annotations

import dataclasses

import numpy as np

from app.evaluation.metric import resample_polyline
from app.perception.divergence import find_divergence_points
from app.perception.pairing import pair_traces
from app.perception.types import StopReason, Trace

WIDTH = 6.0  # the cable width, pixels


def _polyline(*corners: tuple[float, float]) -> np.ndarray:
    """The polyline through ``corners``, one point every 3 px."""
    return resample_polyline(np.array(corners, np.float64), 3.0)


def _on_line(x0: float, x1: float, y_at, *more: tuple[float, float]) -> np.ndarray:
    """Points of the line ``y = y_at(x)`` from ``x0`` to ``x1``."""
    return _polyline((x0, y_at(x0)), (x1, y_at(x1)), *more)


def _points(traces, cfg, parting_run_widths=None):
    div = cfg.divergence
    if parting_run_widths is not None:
        div = dataclasses.replace(div, parting_run_widths=parting_run_widths)
    cables = pair_traces(traces, div.overlap_widths * WIDTH)
    return find_divergence_points(traces, cables, WIDTH, div)


def _near(points, xy, widths=3.0) -> bool:
    return any(np.linalg.norm(np.subtract(p.xy, xy)) <= widths * WIDTH for p in points)


def test_a_comparison_that_simply_ends_is_not_a_parting(cfg):
    """Trace 0 overlaps trace 1 most, but only because trace 1 came along its cable and
    stopped just short of its start: trace 1's end is not where anything went apart. The next
    largest overlap (trace 2, which ran onto trace 0's cable at x = 700) is compared instead."""
    line = lambda x: 300.0  # noqa: E731
    traces = [
        Trace(0, _on_line(0.0, 900.0, line), StopReason.LOST, None),
        Trace(1, _polyline((600.0, 600.0), (600.0, 300.0), (40.0, 300.0)), StopReason.LOST, None),
        Trace(2, _polyline((900.0, 600.0), (700.0, 300.0), (900.0, 300.0)), StopReason.LOST, None),
    ]
    points = _points(traces, cfg, parting_run_widths=0.0)
    assert not _near(points, (40.0, 300.0)), [p.xy for p in points]
    assert _near(points, (700.0, 300.0)), [p.xy for p in points]


def test_a_trace_back_at_its_own_hub_names_that_connector_and_never_pairs(cfg):
    """Traces 0 and 1 start at two connectors of one hub and each ends back at the other's:
    both went wrong (cables run hub to hub), so neither is a pair; the trace-to-connector
    links are kept for the analysis."""
    there = _on_line(0.0, 600.0, lambda x: 200.0, (600.0, 260.0), (0.0, 260.0))
    traces = [
        Trace(0, there, StopReason.OWN_HUB, 1),
        Trace(1, there[::-1].copy(), StopReason.OWN_HUB, 0),
    ]
    cables = pair_traces(traces, cfg.divergence.overlap_widths * WIDTH)
    assert [c.resolved for c in cables] == [False, False]
    assert [c.connectors for c in cables] == [(0, 1), (1, 0)]


def _switch_scene() -> tuple[list[Trace], tuple[float, float]]:
    """Three cables: L1 (y = 400, connectors 0 and 1), L2 (crossing L1 at x = 300 at about
    17 degrees, connectors 2 and 3) and L3 (crossing L1 at x = 200, connectors 4 and 5).

    Trace 0 follows L1 from connector 0 and switches onto L2 at x = 300: its departure.
    Trace 1 follows L1 back from connector 1 and switches onto L3 at x = 200, ending at
    connector 5; trace 4 comes along L3 and switches onto L1 at x = 200, ending at connector 0.
    Trace 5 (L3) and traces 2 and 3 (L2, a resolved pair) are right.

    The hierarchy compares trace 0 with trace 4 (it ends at trace 0's start), which marks
    where trace 4 left L3 at x = 200; every other point lands there too. Only trace 0's
    parting from trace 1 at x = 300, where it runs onto traces 2 and 3, marks its own
    departure."""
    l1 = lambda x: 400.0  # noqa: E731
    l2 = lambda x: 400.0 + 0.3 * (x - 300.0)  # noqa: E731
    l3 = lambda x: 400.0 - 0.3 * (x - 200.0)  # noqa: E731
    at = StopReason.CONNECTOR
    traces = [
        Trace(0, np.vstack([_on_line(0, 300, l1), _on_line(303, 900, l2)]), StopReason.LOST, None),
        Trace(1, np.vstack([_on_line(900, 200, l1), _on_line(197, 0, l3)]), at, 5),
        Trace(2, _on_line(0, 900, l2), at, 3),
        Trace(3, _on_line(900, 0, l2), at, 2),
        Trace(4, np.vstack([_on_line(900, 200, l3), _on_line(197, 0, l1)]), at, 0),
        Trace(5, _on_line(0, 900, l3), at, 4),
    ]
    return traces, (300.0 + 0.7 * WIDTH / 0.3, 400.0)


def test_a_trace_that_switches_cables_is_marked_where_it_parts_from_its_partner(cfg):
    traces, departure = _switch_scene()
    assert cfg.divergence.parting_run_widths > 0
    assert not _near(_points(traces, cfg, parting_run_widths=0.0), departure)
    assert _near(_points(traces, cfg), departure)


def test_cables_touching_side_by_side_part_without_a_point(cfg):
    """L1 (traces 0 and 1) and L2 (traces 2 and 3, a resolved pair) run together from x = 300
    to x = 500 and part again, each trace staying on its cable. Trace 0 is unresolved (it stops
    short of connector 1), but its parting from traces 2 and 3 is no switch: its partner
    trace 1 ran beside it all along, and no trace joined it there."""
    l1 = _on_line(0.0, 900.0, lambda x: 100.0)
    l2 = _polyline((0.0, 300.0), (250.0, 101.0), (550.0, 101.0), (900.0, 300.0))
    traces = [
        Trace(0, l1[:-7].copy(), StopReason.LOST, None),
        Trace(1, l1[::-1].copy(), StopReason.CONNECTOR, 0),
        Trace(2, l2, StopReason.CONNECTOR, 3),
        Trace(3, l2[::-1].copy(), StopReason.CONNECTOR, 2),
    ]
    with_partings = [p.xy for p in _points(traces, cfg)]
    assert with_partings == [p.xy for p in _points(traces, cfg, parting_run_widths=0.0)]


def _touching_scene() -> list[Trace]:
    """L1 (y = 100, connectors 0 and 1) and L2 (connectors 2 and 3), which comes up beside L1,
    runs half a width from it from x = 250 to x = 550 and leaves again. Trace 0 follows L1
    from connector 0 all the way but stops short of connector 1; trace 1 comes back along L1
    from connector 1 and leaves it at x = 700, so L1 from x = 550 to 700 is cable no other
    trace covers. Traces 2 and 3 (L2) are a resolved pair."""
    l1 = _on_line(0.0, 900.0, lambda x: 100.0)
    l2 = _polyline((0.0, 300.0), (250.0, 103.0), (550.0, 103.0), (900.0, 300.0))
    away = _polyline((697.0, 103.0), (800.0, 400.0))
    back = np.vstack([_on_line(900.0, 700.0, lambda x: 100.0), away])
    return [
        Trace(0, l1[:-7].copy(), StopReason.LOST, None),
        Trace(1, back, StopReason.LOST, None),
        Trace(2, l2, StopReason.CONNECTOR, 3),
        Trace(3, l2[::-1].copy(), StopReason.CONNECTOR, 2),
    ]


def test_traces_on_two_touching_cables_that_part_are_no_switch(cfg):
    """Trace 0 and the L2 traces come within the overlap distance where the two cables touch
    (half a width apart) and part at x = 550, where trace 0 goes on along cable no other trace
    covers: that looks like a switch, but the two never ran on one line, each stayed on its
    cable. With the check off the parting is a point; with it on, none is there."""
    traces = _touching_scene()
    parting = (550.0, 100.0)
    assert cfg.divergence.overlap_widths > 0.5  # half a width apart counts as overlapping
    off = dataclasses.replace(
        cfg, divergence=dataclasses.replace(cfg.divergence, shared_line_widths=0.0)
    )
    assert _near(_points(traces, off), parting)
    assert cfg.divergence.shared_line_widths > 0
    assert not _near(_points(traces, cfg), parting), [p.xy for p in _points(traces, cfg)]


def test_a_point_moves_to_where_untraced_cable_leaves_the_shared_stretch(cfg):
    """Trace 0 runs alone along y = 100 and, at x = 400, onto trace 1's path, which it follows
    to the end. Its own cable did not go that way: it leaves the shared stretch at x = 500 and
    goes on down, cable no trace covers (the untraced stretch). The two traces join at x = 400,
    but the wrong turn is at x = 500: there the point goes, not where they joined."""
    traces = [
        Trace(0, _on_line(0.0, 900.0, lambda x: 100.0), StopReason.LOST, None),
        Trace(
            1,
            np.vstack(
                [_polyline((300.0, 300.0), (397.0, 100.0)), _on_line(400, 900, lambda x: 100.0)]
            ),
            StopReason.LOST,
            None,
        ),
    ]
    bare = _polyline((505.0, 110.0), (600.0, 400.0))  # beyond the cover of every trace
    joined, left = (400.0, 100.0), (500.0, 100.0)
    div = cfg.divergence
    cables = pair_traces(traces, div.overlap_widths * WIDTH)
    assert div.snap_reach_widths > 0
    moved = find_divergence_points(traces, cables, WIDTH, div, [bare])
    assert _near(moved, left) and not _near(moved, joined), [p.xy for p in moved]
    off = dataclasses.replace(div, snap_reach_widths=0.0)
    stay = find_divergence_points(traces, cables, WIDTH, off, [bare])
    assert _near(stay, joined) and not _near(stay, left), [p.xy for p in stay]
    # with nothing untraced, nothing moves
    assert [p.xy for p in find_divergence_points(traces, cables, WIDTH, div)] == [
        p.xy for p in stay
    ]


def test_a_point_moves_only_along_the_stretch_the_two_shared(cfg):
    """Trace 1 comes onto trace 0's line at x = 400 and leaves it again at x = 453; untraced
    cable comes near trace 0 only at x = 530, past the end of what the two shared: the points
    stay where the traces join and part."""
    traces = [
        Trace(0, _on_line(0.0, 900.0, lambda x: 100.0), StopReason.LOST, None),
        Trace(
            1,
            np.vstack(
                [
                    _polyline((300.0, 300.0), (397.0, 100.0)),
                    _on_line(400.0, 453.0, lambda x: 100.0),
                    _polyline((456.0, 104.0), (600.0, 300.0)),
                ]
            ),
            StopReason.LOST,
            None,
        ),
    ]
    bare = _polyline((530.0, 110.0), (600.0, 400.0))
    div = cfg.divergence
    cables = pair_traces(traces, div.overlap_widths * WIDTH)
    points = find_divergence_points(traces, cables, WIDTH, div, [bare])
    assert points and all(p.xy[0] < 470.0 for p in points), [p.xy for p in points]
