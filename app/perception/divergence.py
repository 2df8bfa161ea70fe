"""Divergence analysis (METHOD.md steps 6 and 7): where the picture is ambiguous, and how.

Every trace that did not pair up (phase 1, :mod:`app.perception.pairing`) is compared with one
other trace, chosen hierarchically:

(a) a trace that ends at this trace's start connector (at a connector, or back at a connector
    of its own hub): the two ran over the same cable from that connector, one in each
    direction, so they overlap from it until one of them left;
(b) else a resolved pair that shares a connector with it (this trace ended on the pair's
    cable): they overlap up to that connector, back to where this trace joined;
(c) else the trace with the largest overlap with it: where this trace ran onto it (had left
    its own cable) or, if they share the start, where they went apart. Where the other trace
    simply ends there, they did not part, and the next largest overlap is taken.

The divergence point is where the two go from overlapping (closer than ``overlap_widths``) to
apart. Two traces that ran over one cable ran on one line; two that ran over two cables touching
side by side come within the overlap distance too, about half a width apart, and part where the
cables part, each staying on its own. So a point counts only where the two traces, over the
``shared_check_widths`` next to it on the side they shared (before it where they went apart,
after it where one ran onto the other), lie at a median distance of at most
``shared_line_widths`` (unless that is 0); a stretch shared for less than about half that does
not pass. A point that does not pass is dropped: rules (a) and (b) then give way to the next
rule, and rule (c) to none (its next largest overlap is not tried).

Where two cables run over each other for a while, the two traces join (or part) at one end of
that stretch, and the one that went wrong left its own cable at the other end, where that cable
goes on alone, often as cable no trace covers. So each point moves along the stretch its two
traces shared (after it where one ran onto the other, before it where they went apart; as far
as they stay within the overlap distance, and up to ``snap_span_widths``) to the first place
where untraced cable (``untraced``, the stretches of :mod:`app.perception.untraced`) comes
within ``snap_reach_widths`` of it (unless that is 0; untraced cable lies at least
``untraced.cover_widths`` from every trace, so a reach below that moves nothing). With no
untraced cable near, the point stays where the traces join or part.

The hierarchy gives one point per unresolved trace, and the comparison it picks often marks
where the *other* trace went wrong. So, besides it, the *partings* of the unresolved trace are
points (unless ``parting_run_widths`` is 0): where it and another trace, after running together
for at least ``parting_run_widths``, go apart while the unresolved trace, right there, runs onto
a third trace or onto cable that no other trace covers: the signature of a trace switching
cables. (Two traces on two cables that touch side by side for a while also part, each staying
on its own cable, and with its partner trace beside it: no third trace joins.)

A resolved pair is consistent, not proven: where two cables touch at a shallow angle and part,
both traces of one cable can take the same wrong branch, each ending at the other cable's far
connector, and meet there (a swap the reciprocal check cannot see). So the *contacts* of every
resolved pair are points too (unless ``contact_angle_deg`` is 0): where its path and a trace
of another cable come within ``contact_widths`` of each other at no more than
``contact_angle_deg`` (a shallow touch or crossing, not a steep one), without running over
the same cable (over that stretch, half their distances at least half ``overlap_widths``),
away from the path's ends; the point is where they come closest. Until a primitive has tried
them, the pair's cable is not known to be right.

Each point is reported once, with the traces involved, and classified by the local density
rho(d): the number of distinct cables passing within ``density_radius_widths`` of it (each
cable is traced from both ends: half the traces that pass there). rho >=
``cluster_min_cables`` is a cable cluster (Cluster Dilation); fewer is a tangential crossing
(Divergence Push). The motion plans for the points are :mod:`app.perception.motion_plans`'.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy.spatial import cKDTree

from app.config import DivergenceConfig
from app.perception.flag_runs import true_runs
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
    # the unresolved trace and the one it was compared with; at a contact, the resolved
    # pair's first trace and the trace it touches
    traces: tuple[int, int]
    # a contact of a resolved pair (its cable may be a swap), not a trace that went apart
    at_contact: bool = False


class _PathIndex:
    """Nearest-point queries against paths, one k-d tree per path, built once."""

    def __init__(self) -> None:
        # Keyed by the array's id; the array is kept with its tree so that the id cannot be
        # reused by another array while the index lives.
        self._trees: dict[int, tuple[np.ndarray, cKDTree]] = {}

    def near(self, path: np.ndarray, other: np.ndarray, tol: float) -> np.ndarray:
        """For each point of ``path``: is it within ``tol`` of ``other``?"""
        return np.isfinite(self.distance(path, other, tol))

    def distance(self, path: np.ndarray, other: np.ndarray, tol: float) -> np.ndarray:
        """For each point of ``path``: its distance to ``other``, inf beyond ``tol``."""
        if len(other) == 0 or len(path) == 0:
            return np.full(len(path), np.inf)
        dist, _ = self._tree(other).query(path, k=1, distance_upper_bound=tol)
        return dist

    def nearest(self, other: np.ndarray, xy: np.ndarray) -> int:
        """Index of the point of ``other`` nearest ``xy``."""
        return int(self._tree(other).query(xy, k=1)[1])

    def inside(self, other: np.ndarray, xy: np.ndarray, margin: int) -> bool:
        """Is the point of ``other`` nearest ``xy`` at least ``margin`` points from both its
        ends (not where ``other`` starts or stops)?"""
        _, there = self._tree(other).query(xy, k=1)
        return margin <= int(there) < len(other) - margin

    def _tree(self, other: np.ndarray) -> cKDTree:
        key = id(other)
        if key not in self._trees:
            self._trees[key] = (other, cKDTree(other))
        return self._trees[key][1]


def _first_departure(near: np.ndarray, min_run: int) -> int | None:
    """Index of the last overlapping point of the overlap that starts the path; None when the
    path does not start on the other one or never leaves it."""
    runs = true_runs(near)
    if not runs or runs[0][0] > min_run or runs[0][1] >= len(near):
        return None
    return runs[0][1] - 1


def _last_arrival(near: np.ndarray, min_run: int) -> int | None:
    """Index of the first overlapping point of the overlap that ends the path."""
    runs = true_runs(near)
    if not runs or runs[-1][1] < len(near) - min_run or runs[-1][0] == 0:
        return None
    return runs[-1][0]


def find_divergence_points(
    traces: Sequence[Trace],
    cables: Sequence[CableResult],
    width_px: float,
    cfg: DivergenceConfig,
    untraced: Sequence[np.ndarray] = (),
) -> list[DivergencePoint]:
    """Phase 2 for every unresolved trace, then classification by density; see the module
    docstring. ``width_px`` is the measured cable width (image pixels); ``untraced``: the
    stretches of cable no trace covers (:class:`app.perception.untraced.UntracedCable`), each
    an (N, 2) array of image pixels."""
    tol = cfg.overlap_widths * width_px
    min_run = max(2, int(cfg.min_overlap_widths * width_px / 3.0))  # paths are ~3 px apart
    run_len = cfg.parting_run_widths * width_px / 3.0
    resolved = [c for c in cables if c.resolved]
    in_pair = {t for c in resolved for t in c.traces}
    by_end: dict[int, list[int]] = {}
    for i, t in enumerate(traces):
        if t.end_connector is not None:
            by_end.setdefault(t.end_connector, []).append(i)
    index = _PathIndex()
    shared_len = max(2, int(cfg.shared_check_widths * width_px / 3.0))
    line = cfg.shared_line_widths * width_px
    bare = [u for u in untraced if len(u)]
    bare_tree = cKDTree(np.concatenate(bare)) if bare and cfg.snap_reach_widths > 0 else None
    snap_len = max(1, int(cfg.snap_span_widths * width_px / 3.0))
    snap_reach = cfg.snap_reach_widths * width_px

    def shared(path: np.ndarray, other: np.ndarray, k: int, after: bool, n: int) -> np.ndarray:
        # up to n points of the stretch the two share next to point k (k first), after k or
        # before it, as far as the path stays within the overlap distance of the other
        window = path[k : k + n] if after else path[max(0, k - n + 1) : k + 1][::-1]
        near = index.near(window, other, tol)
        near[0] = True  # k itself: the last (or first) shared point
        return window[: int(np.argmin(near)) if not near.all() else len(window)]

    def on_one_line(path: np.ndarray, other: np.ndarray, k: int, after: bool) -> bool:
        # the stretch the two shared next to point k ran on one line (module docstring)
        if line <= 0:
            return True
        stretch = path[k : k + shared_len] if after else path[max(0, k - shared_len) : k + 1]
        return float(np.median(index.distance(stretch, other, np.inf))) <= line

    def place(path: np.ndarray, other: np.ndarray, k: int, after: bool) -> np.ndarray:
        # point k, or where untraced cable leaves the stretch the two shared (module docstring)
        if bare_tree is not None:
            stretch = shared(path, other, k, after, snap_len)
            dist, _ = bare_tree.query(stretch, distance_upper_bound=snap_reach)
            hit = np.flatnonzero(np.isfinite(dist))
            if len(hit):
                return np.asarray(stretch[hit[0]], np.float64)
        return np.asarray(path[k], np.float64)

    found: list[tuple[np.ndarray, int, int]] = []
    for i, t in enumerate(traces):
        if i in in_pair or len(t.path) < 2:
            continue
        # Where this trace overlaps each other trace, computed once for every rule below.
        overlaps = {
            j: index.near(t.path, other.path, tol) for j, other in enumerate(traces) if j != i
        }
        point = None
        # (a) a trace that ends at this one's start: compare with it.
        for j in by_end.get(t.start_connector, []):
            if j == i:
                continue
            k = _first_departure(overlaps[j], min_run)
            if k is not None:
                if on_one_line(t.path, traces[j].path, k, after=False):
                    point = (place(t.path, traces[j].path, k, after=False), j)
                break
        # (b) a resolved pair on the connector where this trace ended.
        if point is None and t.end_connector is not None:
            for c in resolved:
                if t.end_connector in c.connectors:
                    k = _last_arrival(index.near(t.path, c.path, tol), min_run)
                    if k is not None and on_one_line(t.path, c.path, k, after=True):
                        point = (place(t.path, c.path, k, after=True), c.traces[0])
                    break
        # (c) the trace it overlaps most.
        if point is None:
            ranked = []
            for j, near in overlaps.items():
                if len(traces[j].path) < 2:
                    continue
                runs = [r for r in true_runs(near) if r[1] - r[0] >= min_run]
                if runs:
                    longest = max(runs, key=lambda r: r[1] - r[0])
                    ranked.append((longest[1] - longest[0], j, longest))
            for _, j, (s, e) in sorted(ranked, key=lambda c: (-c[0], c[1])):
                # Where this trace ran onto the other one (it left its own cable there); or,
                # when they share this trace's start, where they went apart. Where the other
                # trace ends (or starts) there, they did not part: the next one is compared.
                k = s if s > min_run else e - 1
                if not index.inside(traces[j].path, t.path[k], min_run):
                    continue
                if 0 < k < len(t.path) - 1 and on_one_line(t.path, traces[j].path, k, after=k == s):
                    point = (place(t.path, traces[j].path, k, after=k == s), j)
                break
        if point is not None:
            found.append((np.asarray(point[0], np.float64), i, point[1]))
        if run_len > 0:
            for j, k in _partings(i, traces, overlaps, index, min_run, run_len):
                if on_one_line(t.path, traces[j].path, k, after=False):
                    found.append((place(t.path, traces[j].path, k, after=False), i, j))
    radius = cfg.merge_widths * width_px
    kept = _merge(found, radius)
    contacts = []
    if cfg.contact_angle_deg > 0:
        # after the others: a contact where a trace went apart is that trace's point
        contacts = _merge(_contacts(resolved, traces, index, width_px, cfg, min_run), radius, kept)
    return classify_points(kept, traces, width_px, cfg) + classify_points(
        contacts, traces, width_px, cfg, at_contact=True
    )


def _contacts(
    resolved: Sequence[CableResult],
    traces: Sequence[Trace],
    index: _PathIndex,
    width_px: float,
    cfg: DivergenceConfig,
    min_run: int,
):
    """The shallow contacts of the resolved pairs' paths with the other traces (module
    docstring), as ``(xy, i, j)``: ``i`` the pair's first trace, ``j`` the trace it touches.
    Lengths are in path points (``min_run``: 3 widths; the directions are taken over that
    much each way); a contact within ``2 * min_run`` of either end of the path (where cables
    leave their plugs side by side) does not count, nor one where the other trace starts or
    stops."""
    reach = cfg.contact_widths * width_px
    overlap = cfg.overlap_widths * width_px
    cos_max = float(np.cos(np.radians(cfg.contact_angle_deg)))
    out = []
    for cab in resolved:
        path = cab.path
        if len(path) < 2:
            continue
        for j, other in enumerate(traces):
            if j in cab.traces or len(other.path) < 2:
                continue
            dist = index.distance(path, other.path, reach)
            for s, e in true_runs(np.isfinite(dist)):
                if s < 2 * min_run or e > len(path) - 2 * min_run:
                    continue
                if np.median(dist[s:e]) < 0.5 * overlap:
                    continue  # the other trace runs over this cable here: not a touch
                k = s + int(np.argmin(dist[s:e]))
                m = index.nearest(other.path, path[k])
                if not min_run <= m < len(other.path) - min_run:
                    continue  # the other trace starts or stops there
                cos = abs(float(_direction(path, k, min_run) @ _direction(other.path, m, min_run)))
                if cos >= cos_max:
                    out.append((np.asarray(path[k], np.float64), cab.traces[0], j))
    return out


def _direction(path: np.ndarray, k: int, half: int) -> np.ndarray:
    """The unit direction of ``path`` at point ``k``, over ``half`` points each way."""
    v = path[min(len(path) - 1, k + half)] - path[max(0, k - half)]
    return v / max(float(np.linalg.norm(v)), 1e-9)


def _partings(
    i: int,
    traces: Sequence[Trace],
    overlaps: dict[int, np.ndarray],
    index: _PathIndex,
    min_run: int,
    run_len: float,
):
    """The partings of trace ``i`` that look like a switch of cables (module docstring), as
    ``(j, k)``: ``j`` the trace it parted from, ``k`` the index of the point on trace ``i``.
    ``overlaps``: for each other trace, which points of trace ``i`` it overlaps.
    Lengths are in path points (``min_run``: the shortest shared stretch, 3 widths).

    "Right there" is within ``2 * min_run`` of the parting for a third trace that starts to
    overlap (at a shallow crossing the joining trace comes within reach a little before the
    parted one goes out of it), and the next ``3 * min_run`` for cable no trace covers."""
    path = traces[i].path
    overlaps = {m: flags for m, flags in overlaps.items() if len(traces[m].path) >= 2}
    covered = np.zeros(len(path), bool)  # points of trace i that some other trace overlaps
    # (index, trace) where a trace starts to overlap for at least run_len: i follows its cable
    # from there on (a shorter overlap is a crossing cable passing over i)
    joins: list[tuple[int, int]] = []
    for m, flags in overlaps.items():
        covered |= flags
        joins.extend((s, m) for s, e in true_runs(flags) if s > 0 and e - s >= run_len)
    out = []
    for j, flags in overlaps.items():
        other = traces[j].path
        for s, e in true_runs(flags):
            k = e - 1  # the last point the two share
            if e - s < run_len or not min_run <= k < len(path) - min_run:
                continue
            if not index.inside(other, path[k], min_run):
                continue  # the other trace ends there: they did not part
            onto_third = any(abs(q - k) <= 2 * min_run and n != j for q, n in joins)
            onto_bare = not covered[k + 1 : k + 1 + 3 * min_run].any()
            if onto_third or onto_bare:
                out.append((j, k))
    return out


def _merge(found, radius: float, against=()):
    """One point per ambiguous place: points closer than ``radius`` are one. Points within
    ``radius`` of one in ``against`` (kept already) are left out too; those are not returned."""
    kept: list[tuple[np.ndarray, int, int]] = []
    for xy, i, j in found:
        if all(np.linalg.norm(xy - k[0]) > radius for k in (*against, *kept)):
            kept.append((xy, i, j))
    return kept


def classify_points(
    points,
    traces: Sequence[Trace],
    width_px: float,
    cfg: DivergenceConfig,
    traces_per_cable: int = 2,
    at_contact: bool = False,
) -> list[DivergencePoint]:
    """Divergence points from ``(xy, i, j)`` triples, each classified by its density rho (see
    :func:`_cables_near`; ``traces_per_cable`` is 2 when every cable is traced from both
    ends); ``at_contact`` marks them as contacts of resolved pairs."""
    r = cfg.density_radius_widths * width_px
    out = []
    for xy, i, j in points:
        density = _cables_near(xy, traces, r, traces_per_cable)
        cluster = density >= cfg.cluster_min_cables
        kind = DivergenceKind.CLUSTER if cluster else DivergenceKind.TANGENTIAL
        out.append(
            DivergencePoint(
                xy=(float(xy[0]), float(xy[1])),
                kind=kind,
                density=density,
                traces=(i, j),
                at_contact=at_contact,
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
