"""Reciprocal pairing: a resolved pair is reported once; every other trace from its start."""

from __future__ import annotations

import numpy as np

from app.perception.pairing import pair_traces
from app.perception.types import StopReason, Trace


def _trace(start: int, end: int | None, n: int = 5) -> Trace:
    path = np.stack([np.arange(n, dtype=float) + 10 * start, np.zeros(n)], axis=1)
    stop = StopReason.CONNECTOR if end is not None else StopReason.LOST
    return Trace(start_connector=start, path=path, stop=stop, end_connector=end)


def test_reciprocal_traces_make_one_resolved_cable():
    cables = pair_traces([_trace(0, 1), _trace(1, 0)])
    assert len(cables) == 1
    (cable,) = cables
    assert cable.resolved and cable.connectors == (0, 1) and cable.traces == (0, 1)
    assert np.array_equal(cable.path, _trace(0, 1).path)


def test_many_to_one_and_early_stops_are_unresolved_and_all_reported():
    traces = [_trace(0, 2), _trace(1, 2), _trace(2, 1), _trace(3, None)]
    cables = pair_traces(traces)
    resolved = [c for c in cables if c.resolved]
    assert [c.connectors for c in resolved] == [(1, 2)]
    unresolved = sorted(c.connectors[0] for c in cables if not c.resolved)
    assert unresolved == [0, 3]  # each from its own start connector


def test_odd_connector_out_is_reported_unresolved():
    cables = pair_traces([_trace(0, 1), _trace(1, 0), _trace(2, None)])
    assert [(c.connectors, c.resolved) for c in cables] == [((0, 1), True), ((2, None), False)]


def test_no_traces_no_cables():
    assert pair_traces([]) == []
