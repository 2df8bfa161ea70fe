"""Issue 3's measure: departures caught by divergence points, false points, and the false
points that mark a later switch of a trace already wrong."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from app.evaluation.divergence_score import (
    meetings_and_partings,
    score_divergence,
    switch_points,
    traces_followed,
)
from app.evaluation.ground_truth import SceneGroundTruth
from tests.evaluation.truth_docs import truth_of_paths

WIDTH = 6.0


def _line(y: float) -> list[list[float]]:
    return [[float(x), y] for x in range(100, 1101, 2)]


def _truth() -> SceneGroundTruth:
    """Three straight cables along x, 60 px apart."""
    lines = [np.array(_line(y), np.float64) for y in (200.0, 260.0, 320.0)]
    return truth_of_paths(lines, WIDTH, (1200, 500))


def _switching_trace() -> np.ndarray:
    """On cable 0 to x = 400, across to cable 1 by x = 430, on it to x = 700, across to
    cable 2 by x = 730, on it to the end."""
    return np.array(
        [[x, 200.0] for x in range(100, 401, 3)]
        + [[x, 260.0] for x in range(430, 701, 3)]
        + [[x, 320.0] for x in range(730, 1101, 3)],
        np.float64,
    )


def test_switches_are_where_the_nearest_cable_changes():
    switches = switch_points(_truth(), _switching_trace())
    assert len(switches) == 2
    # Midway across each change of cable.
    np.testing.assert_allclose(switches, [[415.0, 230.0], [715.0, 290.0]], atol=WIDTH)


def test_a_point_at_a_later_switch_is_false_but_counted_apart():
    gt = _truth()
    trace = SimpleNamespace(path=_switching_trace())
    right = SimpleNamespace(path=np.array(_line(260.0), np.float64))  # cable 1, all of it

    def points(*xys):
        return [SimpleNamespace(xy=xy) for xy in xys]

    result = SimpleNamespace(
        traces=[trace, right], divergence_points=points((402.0, 200.0), (715.0, 290.0), (900, 50))
    )
    score = score_divergence(gt, result)
    assert (score.departures, score.caught, score.points) == (1, 1, 3)
    assert score.false_points == 2 and score.false_at_later_switch == 1
    # No points: nothing caught, nothing false.
    empty = score_divergence(gt, SimpleNamespace(traces=[trace], divergence_points=[]))
    assert (empty.caught, empty.false_points, empty.false_at_later_switch) == (0, 0, 0)


def test_a_point_where_a_trace_switched_at_a_shallow_angle_is_caught_at_the_switch():
    """Cable 1 crosses cable 0 at (500, 200) at 8 degrees; the trace from cable 0's start
    goes on along cable 1. It stays within the metric's tolerance of cable 0 for about 8
    widths past the crossing, so its departure lies there; a point at the crossing is more
    than 3 widths from it, and within 3 of the trace's first switch."""
    slope = float(np.tan(np.radians(8.0)))
    xs = np.arange(100.0, 1101.0, 2.0)
    zero = np.stack([xs, np.full_like(xs, 200.0)], axis=1)
    one = np.stack([xs, 200.0 + (xs - 500.0) * slope], axis=1)
    gt = truth_of_paths([zero, one], WIDTH, (1200, 500))
    trace = SimpleNamespace(path=np.concatenate([zero[xs <= 500.0], one[xs > 500.0]]))
    result = SimpleNamespace(traces=[trace], divergence_points=[SimpleNamespace(xy=(500.0, 200.0))])
    score = score_divergence(gt, result)
    assert score.departures == 1
    assert score.caught == 0 and score.caught_at_switch == 1
    # A point near neither is caught by neither.
    far = SimpleNamespace(traces=[trace], divergence_points=[SimpleNamespace(xy=(900.0, 60.0))])
    assert score_divergence(gt, far).caught_at_switch == 0


def test_traces_follow_their_cable_only_from_a_true_end_and_to_its_end():
    gt = _truth()
    whole = np.array(_line(260.0), np.float64)
    result = SimpleNamespace(
        traces=[
            SimpleNamespace(path=whole),  # cable 1, all of it
            SimpleNamespace(path=whole[::-1].copy()),  # the same from its other end
            SimpleNamespace(path=_switching_trace()),  # leaves cable 0 at x = 400
            SimpleNamespace(path=whole[: len(whole) // 2]),  # stops halfway
            SimpleNamespace(path=whole + [0.0, 100.0]),  # starts at no true end
        ],
        divergence_points=[],
    )
    assert traces_followed(gt, result) == [True, True, False, False, False]


def test_two_traces_meet_and_part_where_they_come_within_the_overlap_distance():
    """One path runs along y = 200; the other 60 px above it, down onto it from x = 400 to
    x = 700, and back up. They meet at x = 400 and part at x = 700, each seen from both
    paths; where the two start side by side (within 3 widths of their ends) is no mark."""
    xs = np.arange(100.0, 1101.0, 2.0)
    low = np.stack([xs, np.full_like(xs, 200.0)], axis=1)
    high = np.stack([xs, np.where((xs >= 400) & (xs <= 700), 200.0, 260.0)], axis=1)
    marks = meetings_and_partings([low, high], WIDTH, 0.7)
    assert len(marks) == 4
    np.testing.assert_allclose(np.sort(marks[:, 0]), [400, 400, 700, 700], atol=WIDTH)
    # Side by side from their first points: the meeting there lies at their ends.
    assert len(meetings_and_partings([low, low + [0.0, 3.0]], WIDTH, 0.7)) == 0
    # Too far apart to overlap anywhere.
    assert len(meetings_and_partings([low, low + [0.0, 60.0]], WIDTH, 0.7)) == 0


def test_a_departure_is_markable_where_its_own_cables_other_trace_parts_from_it():
    """The switching trace leaves cable 0 at x = 400. The trace from cable 0's other end
    follows it all the way and parts from the switching trace there: the departure leaves a
    mark in the traces, and its cable's other trace went right. Without that trace, only the
    trace of cable 1 meets the switching trace, at x = 430 on cable 1, too far to mark the
    departure, and the cable's other trace is missing."""
    gt = _truth()
    switching = SimpleNamespace(path=_switching_trace())
    back = SimpleNamespace(path=np.array(_line(200.0), np.float64)[::-1].copy())
    one = SimpleNamespace(path=np.array(_line(260.0), np.float64))
    with_partner = SimpleNamespace(traces=[switching, back, one], divergence_points=[])
    score = score_divergence(gt, with_partner, overlap_widths=0.7)
    assert score.departures == 1 and score.caught == 0
    assert score.markable_flags == (True,) and score.partner_wrong_flags == (False,)
    alone = SimpleNamespace(traces=[switching, one], divergence_points=[])
    score = score_divergence(gt, alone, overlap_widths=0.7)
    assert score.markable_flags == (False,) and score.partner_wrong_flags == (True,)
    # A point at the departure marks it, whatever the traces show.
    pointed = SimpleNamespace(
        traces=[switching, one], divergence_points=[SimpleNamespace(xy=(400.0, 200.0))]
    )
    assert score_divergence(gt, pointed, overlap_widths=0.7).markable_flags == (True,)
    # Without the overlap distance the bound is not worked out.
    assert score_divergence(gt, alone).markable_flags == ()
