"""Bi-directional tracing and reciprocal pairing (METHOD.md steps 4 and 5).

Every connector starts a trace, so each cable is traced twice, once from each end. A pair of
connectors (A, B) is resolved when the trace from A ends at B and the trace from B ends at A,
and (with ``min_agreement`` above 0) the two traces ran over one line between them: each lies
within ``agree_px`` of the other for at least that share of its length. Two traces that meet
each other's connectors by different ways are not one cable traced twice: one of them left
its cable and came back onto it (where two cables cross twice, a trace that goes straight on
at both crossings runs along the other cable in between and ends at its own cable's far end).

A resolved pair is reported once, as one path from A to B: where the two traces agree (closer
than ``agree_px``) the path is their midline, elsewhere the trace from A. Every other trace is
reported on its own, from its start connector, so that the part of it that is right still counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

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


def _arc(path: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])


def _project_near_vertex(poly: np.ndarray, j: np.ndarray, p: np.ndarray) -> np.ndarray:
    """For each point ``p[n]``, its nearest point on the two segments of ``poly`` that meet at
    vertex ``j[n]``."""
    best = poly[j].copy()
    best_d = np.linalg.norm(best - p, axis=1)
    for k in (j - 1, j + 1):
        ok = (k >= 0) & (k < len(poly))
        kk = np.clip(k, 0, len(poly) - 1)
        seg = poly[kk] - poly[j]
        t = np.einsum("ij,ij->i", p - poly[j], seg) / np.maximum(
            np.einsum("ij,ij->i", seg, seg), 1e-12
        )
        q = poly[j] + np.clip(t, 0.0, 1.0)[:, None] * seg
        d = np.linalg.norm(q - p, axis=1)
        better = ok & (d < best_d)
        best[better], best_d[better] = q[better], d[better]
    return best


def merge_pair_paths(a: np.ndarray, b: np.ndarray, agree_px: float) -> np.ndarray:
    """One path from ``a``'s start to ``b``'s start out of two traces of one cable in opposite
    directions. Each point of ``a`` is matched to reversed ``b`` at about the same share of the
    way along (so a cable that crosses itself is never matched to its other pass) and, where
    they agree (closer than ``agree_px``), replaced by the midpoint of it and its nearest point
    on reversed ``b``. Reversed ``b`` beyond the last match replaces ``a``'s own unmatched end
    (``a`` stops short of ``b``'s connector), so the path ends at that connector."""
    a = np.asarray(a, np.float64)
    rb = np.asarray(b, np.float64)[::-1]
    if len(a) < 2 or len(rb) < 2:
        return a.copy()
    arc_a, arc_b = _arc(a), _arc(rb)
    expected = arc_a * (arc_b[-1] / max(arc_a[-1], 1e-9))
    k = min(8, len(rb))
    dist, idx = cKDTree(rb).query(a, k=k, distance_upper_bound=agree_px)
    dist, idx = dist.reshape(len(a), k), idx.reshape(len(a), k)
    found = np.isfinite(dist)
    off = np.where(found, np.abs(arc_b[np.minimum(idx, len(rb) - 1)] - expected[:, None]), np.inf)
    pick = np.argmin(off, axis=1)
    rows = np.arange(len(a))
    # The same place on the cable: about as far along, give or take a tenth of its length.
    ok = off[rows, pick] <= 0.1 * arc_b[-1] + 3.0 * agree_px
    if not ok.any():
        return np.concatenate([a, rb[-1:]])
    j = idx[rows, pick]
    merged = a.copy()
    merged[ok] = 0.5 * (a[ok] + _project_near_vertex(rb, j[ok], a[ok]))
    merged[0] = a[0]
    last_a = int(np.flatnonzero(ok)[-1])
    return np.concatenate([merged[: last_a + 1], rb[j[last_a] + 1 :]])


def path_agreement(a: np.ndarray, b: np.ndarray, agree_px: float) -> float:
    """The smaller of the shares of ``a``'s points within ``agree_px`` of ``b`` and of
    ``b``'s within ``agree_px`` of ``a`` (paths as dense as traces are: a few pixels apart);
    0 for an empty path."""
    a = np.asarray(a, np.float64).reshape(-1, 2)
    b = np.asarray(b, np.float64).reshape(-1, 2)
    if len(a) == 0 or len(b) == 0:
        return 0.0
    near_a = cKDTree(b).query(a, distance_upper_bound=agree_px)[0] <= agree_px
    near_b = cKDTree(a).query(b, distance_upper_bound=agree_px)[0] <= agree_px
    return float(min(near_a.mean(), near_b.mean()))


def pair_traces(
    traces: Sequence[Trace], agree_px: float, min_agreement: float = 0.0
) -> list[CableResult]:
    """Resolved pairs once (their two traces merged where closer than ``agree_px``), then every
    other trace from its start (in connector order). Only traces that stopped at a connector
    pair up (one back at its own hub names that hub's connector, and went wrong), and with
    ``min_agreement`` above 0 only two traces that ran over one line (:func:`path_agreement`
    at least that)."""
    by_start = {t.start_connector: i for i, t in enumerate(traces)}
    pairs: list[tuple[int, ...]] = []
    used: set[int] = set()
    for i, t in enumerate(traces):
        j = by_start.get(t.end_connector) if t.end_connector is not None else None
        if i in used or j is None or j == i:
            continue
        both_at_connectors = (
            t.stop is StopReason.CONNECTOR and traces[j].stop is StopReason.CONNECTOR
        )
        if (
            both_at_connectors
            and traces[j].end_connector == t.start_connector
            and (
                min_agreement <= 0.0
                or path_agreement(t.path, traces[j].path, agree_px) >= min_agreement
            )
        ):
            pairs.append((i, j))
            used.update((i, j))
    singles = [(i,) for i in range(len(traces)) if i not in used]
    cables = []
    for k, group in enumerate(pairs + singles):
        t = traces[group[0]]
        path = (
            merge_pair_paths(t.path, traces[group[1]].path, agree_px) if len(group) == 2 else t.path
        )
        cables.append(
            CableResult(
                id=k,
                connectors=(t.start_connector, t.end_connector),
                resolved=len(group) == 2,
                path=path,
                stop=t.stop,
                traces=group,
            )
        )
    return cables
