"""Reciprocal pairing: a resolved pair is reported once; every other trace from its start."""

from __future__ import annotations

import numpy as np

from app.perception.pairing import merge_pair_paths, pair_traces
from app.perception.types import StopReason, Trace

AGREE = 4.0


def _trace(start: int, end: int | None, n: int = 5) -> Trace:
    path = np.stack([np.arange(n, dtype=float) + 10 * start, np.zeros(n)], axis=1)
    stop = StopReason.CONNECTOR if end is not None else StopReason.LOST
    return Trace(start_connector=start, path=path, stop=stop, end_connector=end)


def test_reciprocal_traces_make_one_resolved_cable():
    cables = pair_traces([_trace(0, 1), _trace(1, 0)], AGREE)
    assert len(cables) == 1
    (cable,) = cables
    assert cable.resolved and cable.connectors == (0, 1) and cable.traces == (0, 1)
    assert np.array_equal(cable.path[0], _trace(0, 1).path[0])
    assert np.array_equal(cable.path[-1], _trace(1, 0).path[0])  # ends at the partner


def test_many_to_one_and_early_stops_are_unresolved_and_all_reported():
    traces = [_trace(0, 2), _trace(1, 2), _trace(2, 1), _trace(3, None)]
    cables = pair_traces(traces, AGREE)
    resolved = [c for c in cables if c.resolved]
    assert [c.connectors for c in resolved] == [(1, 2)]
    unresolved = sorted(c.connectors[0] for c in cables if not c.resolved)
    assert unresolved == [0, 3]  # each from its own start connector


def test_odd_connector_out_is_reported_unresolved():
    cables = pair_traces([_trace(0, 1), _trace(1, 0), _trace(2, None)], AGREE)
    assert [(c.connectors, c.resolved) for c in cables] == [((0, 1), True), ((2, None), False)]


def test_no_traces_no_cables():
    assert pair_traces([], AGREE) == []


def _loop_cable(n: int = 3000) -> np.ndarray:
    """A cable that crosses itself twice (a prolate cycloid: two loops), ~3000 px long."""
    theta = np.linspace(np.pi, 5 * np.pi, n)
    return np.stack([100 + 95 * theta - 150 * np.sin(theta), 300 - 150 * np.cos(theta)], axis=1)


def _sampled(true: np.ndarray, step: float, rng: np.random.Generator, noise: float) -> np.ndarray:
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(true, axis=0), axis=1))])
    s = np.arange(0.0, arc[-1], step)
    pts = np.stack([np.interp(s, arc, true[:, 0]), np.interp(s, arc, true[:, 1])], axis=1)
    return pts + rng.normal(0.0, noise, pts.shape)


def _dist_to(path: np.ndarray, true: np.ndarray) -> np.ndarray:
    return np.min(np.linalg.norm(path[:, None, :] - true[None, :, :], axis=2), axis=1)


def test_a_resolved_pair_is_one_path_from_connector_to_connector_nearer_the_cable():
    rng = np.random.default_rng(3)
    true = _loop_cable()
    a = _sampled(true, 7.0, rng, 1.2)[:-2]  # stops short of the far connector
    b = _sampled(true[::-1], 6.0, rng, 1.2)[:-1]
    a[0], b[0] = true[0], true[-1]
    merged = merge_pair_paths(a, b, agree_px=5.0)
    assert np.array_equal(merged[0], true[0]) and np.array_equal(merged[-1], true[-1])
    steps = np.linalg.norm(np.diff(merged, axis=0), axis=1)
    assert steps.max() < 14.0
    assert _dist_to(merged, true).max() < 5.0  # never matched to a loop's other pass
    arc = np.cumsum(steps)[-1]
    true_len = np.linalg.norm(np.diff(true, axis=0), axis=1).sum()
    assert abs(arc - true_len) < 0.05 * true_len
    # The midline of two noisy traces lies nearer the cable than either trace.
    assert _dist_to(merged, true).mean() < 0.85 * min(
        _dist_to(a, true).mean(), _dist_to(b, true).mean()
    )


def test_a_pair_that_disagrees_keeps_the_first_trace_where_they_differ():
    a = np.stack([np.arange(0.0, 300.0, 5.0), np.zeros(60)], axis=1)
    b = a[::-1].copy()
    b[20:40, 1] += 30.0  # the second trace wanders off in the middle
    merged = merge_pair_paths(a, b, agree_px=4.0)
    assert np.allclose(merged[:, 1], 0.0)
    assert np.array_equal(merged[-1], b[0])
