"""Bi-directional tracing and reciprocal pairing (METHOD.md steps 4 and 5).

Every connector starts a trace, so each cable is traced twice, once from each end. A pair of
connectors (A, B) is resolved when the trace from A ends at B and the trace from B ends at A;
it is then reported once, as one path from A to B. Every other trace is reported on its own,
from its start connector, so that the part of it that is right still counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.perception.types import StopReason, Trace


@dataclass(frozen=True)
class CableResult:
    """One cable of the final answer."""

    id: int
    connectors: tuple[int, int | None]  # (start, end); end None when the trace stopped elsewhere
    resolved: bool
    path: np.ndarray  # (N, 2) image pixels, from connectors[0]
    stop: StopReason
    traces: tuple[int, ...]  # indices of the traces this entry comes from


def pair_traces(traces: Sequence[Trace]) -> list[CableResult]:
    """Resolved pairs once, then every other trace from its start (in connector order)."""
    by_start = {t.start_connector: i for i, t in enumerate(traces)}
    pairs: list[tuple[int, ...]] = []
    used: set[int] = set()
    for i, t in enumerate(traces):
        j = by_start.get(t.end_connector) if t.end_connector is not None else None
        if i in used or j is None or j == i:
            continue
        if traces[j].end_connector == t.start_connector:
            pairs.append((i, j))
            used.update((i, j))
    singles = [(i,) for i in range(len(traces)) if i not in used]
    cables = []
    for k, group in enumerate(pairs + singles):
        t = traces[group[0]]
        cables.append(
            CableResult(
                id=k,
                connectors=(t.start_connector, t.end_connector),
                resolved=len(group) == 2,
                path=t.path,
                stop=t.stop,
                traces=group,
            )
        )
    return cables
