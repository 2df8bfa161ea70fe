"""Divergence analysis (METHOD.md steps 6 and 7): where the picture is ambiguous, and how.

Every trace that did not pair up (phase 1, :mod:`app.perception.pairing`) is compared with one
other trace, chosen hierarchically:

(a) a trace that ends at this trace's start connector: the two ran over the same cable from
    that connector, one in each direction, so they overlap from it until one of them left;
(b) else a resolved pair that shares a connector with it (this trace ended on the pair's
    cable): they overlap up to that connector, back to where this trace joined;
(c) else the trace with the largest overlap with it: where this trace ran onto it (had left
    its own cable) or, if they share the start, where they went apart.

The divergence point is where the two go from overlapping (closer than ``overlap_widths``) to
apart. Each point is reported once, with the traces involved, and classified by the local
density rho(d): the number of distinct cables passing within ``density_radius_widths`` of
it (each cable is traced from both ends: half the traces that pass there).
rho >= ``cluster_min_cables`` is a cable cluster (Cluster Dilation); fewer is a tangential
crossing (Divergence Push).

Not here yet (issue 3): the Cable Distance Transform, its ridges, and the push and dilation
plans.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy.spatial import cKDTree

from app.config import DivergenceConfig
from app.perception.pairing import CableResult
from app.perception.types import Trace


class DivergenceKind(StrEnum):
    TANGENTIAL = "tangential"
    CLUSTER = "cluster"


@dataclass(frozen=True)
class DivergencePoint:
    """An ambiguous place: two traces that overlapped went apart here (image pixels)."""

    xy: tuple[float, float]
    kind: DivergenceKind
    density: int
    traces: tuple[int, int]  # the unresolved trace and the one it was compared with


class _PathIndex:
    """Nearest-point queries against paths, one k-d tree per path, built once."""

    def __init__(self) -> None:
        self._trees: dict[int, cKDTree] = {}

    def near(self, path: np.ndarray, other: np.ndarray, tol: float) -> np.ndarray:
        """For each point of ``path``: is it within ``tol`` of ``other``?"""
        if len(other) == 0 or len(path) == 0:
            return np.zeros(len(path), bool)
        key = id(other)
        tree = self._trees.get(key)
        if tree is None:
            tree = self._trees[key] = cKDTree(other)
        dist, _ = tree.query(path, k=1, distance_upper_bound=tol)
        return np.isfinite(dist)


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges of the True runs of ``flags``."""
    padded = np.concatenate([[False], flags, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _first_departure(near: np.ndarray, min_run: int) -> int | None:
    """Index of the last overlapping point of the overlap that starts the path; None when the
    path does not start on the other one or never leaves it."""
    runs = _runs(near)
    if not runs or runs[0][0] > min_run or runs[0][1] >= len(near):
        return None
    return runs[0][1] - 1


def _last_arrival(near: np.ndarray, min_run: int) -> int | None:
    """Index of the first overlapping point of the overlap that ends the path."""
    runs = _runs(near)
    if not runs or runs[-1][1] < len(near) - min_run or runs[-1][0] == 0:
        return None
    return runs[-1][0]


def find_divergence_points(
    traces: Sequence[Trace],
    cables: Sequence[CableResult],
    width_px: float,
    cfg: DivergenceConfig,
) -> list[DivergencePoint]:
    """Phase 2 for every unresolved trace, then classification by density; see the module
    docstring. ``width_px`` is the measured cable width (image pixels)."""
    tol = cfg.overlap_widths * width_px
    min_run = max(2, int(cfg.min_overlap_widths * width_px / 3.0))  # paths are ~3 px apart
    resolved = [c for c in cables if c.resolved]
    in_pair = {t for c in resolved for t in c.traces}
    by_end: dict[int, list[int]] = {}
    for i, t in enumerate(traces):
        if t.end_connector is not None:
            by_end.setdefault(t.end_connector, []).append(i)
    index = _PathIndex()
    _near = index.near
    found: list[tuple[np.ndarray, int, int]] = []
    for i, t in enumerate(traces):
        if i in in_pair or len(t.path) < 2:
            continue
        point = None
        # (a) a trace that ends at this one's start: compare with it, reversed.
        for j in by_end.get(t.start_connector, []):
            if j == i:
                continue
            k = _first_departure(_near(t.path, traces[j].path[::-1], tol), min_run)
            if k is not None:
                point = (t.path[k], j)
                break
        # (b) a resolved pair on the connector where this trace ended.
        if point is None and t.end_connector is not None:
            for c in resolved:
                if t.end_connector in c.connectors:
                    k = _last_arrival(_near(t.path, c.path, tol), min_run)
                    if k is not None:
                        point = (t.path[k], c.traces[0])
                    break
        # (c) the trace it overlaps most.
        if point is None:
            best = None
            for j, other in enumerate(traces):
                if j == i or len(other.path) < 2:
                    continue
                near = _near(t.path, other.path, tol)
                runs = [r for r in _runs(near) if r[1] - r[0] >= min_run]
                if not runs:
                    continue
                longest = max(runs, key=lambda r: r[1] - r[0])
                if best is None or longest[1] - longest[0] > best[0]:
                    best = (longest[1] - longest[0], longest, j)
            if best is not None:
                (s, e), j = best[1], best[2]
                # Where this trace ran onto the other one (it left its own cable there); or,
                # when they share this trace's start, where they went apart.
                k = s if s > min_run else e - 1
                if 0 < k < len(t.path) - 1:
                    point = (t.path[k], j)
        if point is not None:
            found.append((np.asarray(point[0], np.float64), i, point[1]))
    return classify_points(_merge(found, cfg.merge_widths * width_px), traces, width_px, cfg)


def _merge(found, radius: float):
    """One point per ambiguous place: points closer than ``radius`` are one."""
    kept: list[tuple[np.ndarray, int, int]] = []
    for xy, i, j in found:
        if all(np.linalg.norm(xy - k[0]) > radius for k in kept):
            kept.append((xy, i, j))
    return kept


def classify_points(
    points,
    traces: Sequence[Trace],
    width_px: float,
    cfg: DivergenceConfig,
    traces_per_cable: int = 2,
) -> list[DivergencePoint]:
    """Divergence points from ``(xy, i, j)`` triples, each classified by its density rho (see
    :func:`_cables_near`; ``traces_per_cable`` is 2 when every cable is traced from both
    ends)."""
    r = cfg.density_radius_widths * width_px
    out = []
    for xy, i, j in points:
        density = _cables_near(xy, traces, r, traces_per_cable)
        cluster = density >= cfg.cluster_min_cables
        kind = DivergenceKind.CLUSTER if cluster else DivergenceKind.TANGENTIAL
        out.append(
            DivergencePoint(
                xy=(float(xy[0]), float(xy[1])), kind=kind, density=density, traces=(i, j)
            )
        )
    return out


def _cables_near(
    xy: np.ndarray, traces: Sequence[Trace], r: float, traces_per_cable: int = 2
) -> int:
    """rho(d): how many distinct cables pass within ``r`` of ``xy``. Every cable is traced
    twice, once from each end, so it is half the number of traces that pass there (rounded
    up); ``traces_per_cable`` 1 for one-way tracing."""
    passing = sum(
        1 for t in traces if len(t.path) and float(np.min(np.linalg.norm(t.path - xy, axis=1))) <= r
    )
    return -(-passing // traces_per_cable)
