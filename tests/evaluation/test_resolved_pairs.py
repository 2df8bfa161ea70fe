"""Resolved pairs against the truth: a pair both of whose traces took the same wrong branch is
consistent, half right in the §3 metric, and counted wrong here."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from app.evaluation.metric import score_scene
from app.evaluation.resolved_pairs import resolved_pairs_right, true_ends_of_connectors
from app.perception.pairing import pair_traces
from app.perception.types import Connector, StopReason, Trace
from tests.evaluation.truth_docs import truth_of_paths

WIDTH = 6.0
XS = np.arange(100.0, 1101.0, 2.0)


def _kissing(y_far: float) -> np.ndarray:
    """A cable from (100, 250 -/+ 60) that touches the other at x = 600 and leaves again."""
    y = 250.0 + y_far * np.abs(XS - 600.0) / 500.0
    return np.stack([XS, y], axis=1)


CABLES = [_kissing(-60.0), _kissing(60.0)]  # both pass (600, 250)


def _connectors() -> list[Connector]:
    ends = [CABLES[0][0], CABLES[1][0], CABLES[0][-1], CABLES[1][-1]]
    return [Connector(k, (float(p[0]), float(p[1])), None, k // 2, 1.0) for k, p in enumerate(ends)]


def _trace(start: int, end: int, path: np.ndarray) -> Trace:
    return Trace(start, path, StopReason.CONNECTOR, end)


def _result(traces: list[Trace]) -> SimpleNamespace:
    return SimpleNamespace(connectors=_connectors(), cables=pair_traces(traces, 2.0 * WIDTH))


def test_right_traces_make_right_pairs() -> None:
    gt = truth_of_paths(CABLES, WIDTH, (1200, 500))
    traces = [
        _trace(0, 2, CABLES[0]),
        _trace(1, 3, CABLES[1]),
        _trace(2, 0, CABLES[0][::-1]),
        _trace(3, 1, CABLES[1][::-1]),
    ]
    assert resolved_pairs_right(gt, _result(traces)) == (2, 2)


def test_a_symmetric_swap_is_resolved_scored_half_and_counted_wrong() -> None:
    gt = truth_of_paths(CABLES, WIDTH, (1200, 500))
    half = len(XS) // 2 + 1
    # From connector 0 along cable 0 to the touch, then on along cable 1 to its far end (3);
    # from 3 back along cable 1 to the touch, then cable 0 to connector 0: the two meet.
    zero_to_three = np.concatenate([CABLES[0][:half], CABLES[1][half:]])
    one_to_two = np.concatenate([CABLES[1][:half], CABLES[0][half:]])
    traces = [
        _trace(0, 3, zero_to_three),
        _trace(1, 2, one_to_two),
        _trace(2, 1, one_to_two[::-1]),
        _trace(3, 0, zero_to_three[::-1]),
    ]
    result = _result(traces)
    assert sum(c.resolved for c in result.cables) == 2
    # each pair's one path is right up to the touch: about half of each cable
    assert 45.0 < score_scene(gt, [c.path for c in result.cables]).percent_correct < 55.0
    assert resolved_pairs_right(gt, result) == (0, 2)


def test_a_connector_far_from_every_true_end_stands_for_none() -> None:
    gt = truth_of_paths(CABLES, WIDTH, (1200, 500))
    far = SimpleNamespace(connectors=[Connector(7, (600.0, 50.0), None, None, 1.0)], cables=[])
    assert true_ends_of_connectors(gt, far) == {7: None}
    near = true_ends_of_connectors(gt, SimpleNamespace(connectors=_connectors(), cables=[]))
    assert near == {0: (0, 0), 1: (1, 0), 2: (0, 1), 3: (1, 1)}
