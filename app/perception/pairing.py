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
    used: set[int] = set()
    cables: list[CableResult] = []
    for i, t in enumerate(traces):
        if i in used:
            continue
        j = by_start.get(t.end_connector) if t.end_connector is not None else None
        back = traces[j] if j is not None else None
        if back is not None and back.end_connector == t.start_connector and j != i:
            used.update((i, j))
            cables.append(
                CableResult(
                    id=len(cables),
                    connectors=(t.start_connector, t.end_connector),
                    resolved=True,
                    path=t.path,
                    stop=t.stop,
                    traces=(i, j),
                )
            )
    for i, t in enumerate(traces):
        if i in used:
            continue
        cables.append(
            CableResult(
                id=len(cables),
                connectors=(t.start_connector, t.end_connector),
                resolved=False,
                path=t.path,
                stop=t.stop,
                traces=(i,),
            )
        )
    return cables
