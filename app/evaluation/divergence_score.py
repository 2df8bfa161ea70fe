"""How well the divergence points mark where traces go wrong (issue 3's measure).

For every trace that starts at a true cable end but does not follow its cable to the end, the
*departure* is the point of the true cable where the trace left it (the end of the prefix the
§3 walk credits). A departure is *caught* when a divergence point lies within
``3 * cable_width_px`` of it. A divergence point is *false* when no departure lies that near.

Only a trace's first departure counts. A trace that went wrong can switch cables again later,
and a point there marks a real switch that the measure calls false: ``false_at_later_switch``
counts those (a switch is where the true cable nearest the trace changes, reading only the
trace's points that lie on one cable and clear of every other; a later one is any but the
trace's first).

Where a trace switches onto a cable that runs at a shallow angle to its own, it stays within
the metric's tolerance of its own cable for several widths past the place it switched, so the
departure lies that far on. ``caught_at_switch_flags`` also counts a departure caught when a
point lies within ``3 * cable_width_px`` of its trace's first switch.

What any comparison of the traces could mark. The divergence analysis reads only the traces:
a departure leaves a mark in them only where two traces meet or part near it (come within the
overlap distance of each other, or go out of it). ``markable_flags`` says, for each
departure, whether such a place (away from both traces' ends), or a reported point, lies
within ``3 * cable_width_px`` of it: the share of departures that any analysis comparing
these traces could catch, whatever it chose to report. ``partner_wrong_flags`` says whether
the trace from the other end of the departing trace's own cable went wrong too (or there is
none): then the two traces of the cable do not run along each other up to the departure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import (
    FULL_FRACTION,
    followed_length,
    match_tolerance_px,
    resample_polyline,
    start_radius_px,
)
from app.perception.flag_runs import true_runs
from app.perception.pipeline import PerceptionResult

CATCH_WIDTHS = 3.0


@dataclass(frozen=True)
class DivergenceScore:
    # for each departure (a trace that left its cable, in :func:`departures`' order): whether a
    # divergence point lies within CATCH_WIDTHS widths of it
    caught_flags: tuple[bool, ...]
    points: int  # divergence points reported
    false_points: int  # of those, with no departure within CATCH_WIDTHS widths
    false_at_later_switch: int = 0  # of those, within CATCH_WIDTHS widths of a later switch
    # for each departure: caught, or a point within CATCH_WIDTHS widths of its trace's first
    # switch (the place it went onto the other cable)
    caught_at_switch_flags: tuple[bool, ...] = ()
    # for each departure: a divergence point, or a place where two traces meet or part, lies
    # within CATCH_WIDTHS widths of it (empty when the overlap distance was not given)
    markable_flags: tuple[bool, ...] = ()
    # for each departure: the trace from the other end of its cable went wrong too (or none)
    partner_wrong_flags: tuple[bool, ...] = ()

    @property
    def departures(self) -> int:
        return len(self.caught_flags)

    @property
    def caught(self) -> int:
        return sum(self.caught_flags)

    @property
    def caught_at_switch(self) -> int:
        return sum(self.caught_at_switch_flags)

    @property
    def markable(self) -> int:
        return sum(self.markable_flags)

    @property
    def partner_wrong(self) -> int:
        return sum(self.partner_wrong_flags)


def _point_at_length(path: np.ndarray, length: float) -> np.ndarray:
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(steps)])
    return path[min(int(np.searchsorted(cum, length)), len(path) - 1)]


def switch_points(
    gt: SceneGroundTruth, path: np.ndarray, trees: list[cKDTree] | None = None
) -> np.ndarray:
    """Where ``path`` goes from one true cable to another: midway between its last point on
    the old one and its first on the new one, reading only points within the match tolerance
    of one cable and more than twice that from every other. (k, 2) image pixels. ``trees``:
    k-d trees of the true cables' paths (built here when not given)."""
    tol = match_tolerance_px(gt.cable_width_px)
    q = resample_polyline(np.asarray(path, np.float64))
    if len(q) < 2 or len(gt.cables) < 2:
        return np.zeros((0, 2))
    trees = trees or [cKDTree(resample_polyline(c.path)) for c in gt.cables]
    dist = np.stack([t.query(q)[0] for t in trees], axis=1)
    order = np.sort(dist, axis=1)
    on_one = (order[:, 0] <= tol) & (order[:, 1] > 2 * tol)
    labels = np.where(on_one, np.argmin(dist, axis=1), -1)
    out, last, last_k = [], -1, -1
    for k, label in enumerate(labels):
        if label < 0:
            continue
        if last >= 0 and label != last:
            out.append(0.5 * (q[last_k] + q[k]))
        last, last_k = label, k
    return np.array(out, np.float64).reshape(-1, 2)


@dataclass(frozen=True)
class Departure:
    """Where a trace left its true cable: the point, the true cable (its index in the ground
    truth), that cable's path as the trace ran along it (reversed when the trace started at its
    second end), and the trace's path."""

    point: np.ndarray
    cable: int
    true_path: np.ndarray
    trace_path: np.ndarray
    # the trace from the other end of this cable went wrong too, or no trace starts there
    partner_wrong: bool = False


def _own_cable(gt: SceneGroundTruth, start: np.ndarray, r_start: float) -> tuple[int, bool] | None:
    """The true cable whose end is nearest ``start`` (its index, and whether that is its
    second end), or None when no end lies within ``r_start``."""
    ends = [(k, rev) for k in range(len(gt.cables)) for rev in (False, True)]
    dists = [
        np.linalg.norm((gt.cables[k].path[-1] if rev else gt.cables[k].path[0]) - start)
        for k, rev in ends
    ]
    i = int(np.argmin(dists)) if dists else -1
    if i < 0 or dists[i] > r_start:
        return None
    return ends[i]


def _followed(
    gt: SceneGroundTruth, trace_path: np.ndarray, r_start: float
) -> tuple[tuple[int, bool], np.ndarray, float, float] | None:
    """For a trace starting at a true cable end: (that end, as :func:`_own_cable` gives it;
    the cable's path as the trace ran along it, its length, the length the trace followed);
    None for any other trace."""
    if len(trace_path) < 2:
        return None
    own = _own_cable(gt, trace_path[0], r_start)
    if own is None:
        return None
    k, rev = own
    true_path = gt.cables[k].path[::-1] if rev else gt.cables[k].path
    length = float(np.linalg.norm(np.diff(true_path, axis=0), axis=1).sum())
    followed = followed_length(true_path, trace_path, gt.cable_width_px, gt.px_per_cm)
    return own, true_path, length, followed


def follow_outcomes(
    gt: SceneGroundTruth, result: PerceptionResult
) -> tuple[list[bool], list[Departure]]:
    """One pass over the traces of ``result``: for every trace, in order, whether it starts at
    a true cable end (within the metric's start radius) and follows that cable to the end (98%
    of it); and the first departure of every trace that starts at a true end and does not."""
    r_start = start_radius_px(gt.cable_width_px, gt.px_per_cm)
    followed_flags: list[bool] = []
    ends: list[tuple[int, bool] | None] = []  # each trace's own cable, and whether its 2nd end
    wrong: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
    for trace in result.traces:
        path = np.asarray(trace.path)
        found = _followed(gt, path, r_start)
        if found is None:
            followed_flags.append(False)
            ends.append(None)
            continue
        own, true_path, length, followed = found
        ends.append(own)
        followed_flags.append(followed >= FULL_FRACTION * length)
        if not followed_flags[-1]:
            wrong.append((len(ends) - 1, true_path, path, _point_at_length(true_path, followed)))
    out = []
    for i, true_path, path, point in wrong:
        cable, second = ends[i]
        partner_right = any(
            end == (cable, not second) and followed_flags[m] for m, end in enumerate(ends)
        )
        out.append(Departure(point, cable, true_path, path, partner_wrong=not partner_right))
    return followed_flags, out


def departures(gt: SceneGroundTruth, result: PerceptionResult) -> list[Departure]:
    """The first departure of every trace of ``result`` that starts at a true cable end (within
    the metric's start radius) and does not follow its cable to the end (98% of it)."""
    return follow_outcomes(gt, result)[1]


def traces_followed(gt: SceneGroundTruth, result: PerceptionResult) -> list[bool]:
    """For every trace of ``result``, in order: does it start at a true cable end and follow
    that cable to the end (98% of it)?"""
    return follow_outcomes(gt, result)[0]


def meetings_and_partings(
    paths: Sequence[np.ndarray], width_px: float, overlap_widths: float, margin_widths: float = 3.0
) -> np.ndarray:
    """Every place where two of ``paths`` meet or part: both ends of every run of one path's
    points that lie within ``overlap_widths * width_px`` of another path, where that end lies
    at least ``margin_widths`` widths (along both paths) from either path's ends. (k, 2)."""
    tol = overlap_widths * width_px
    margin = margin_widths * width_px
    usable = [np.asarray(p, np.float64) for p in paths if len(p) >= 2]
    trees = [cKDTree(p) for p in usable]
    along = [
        np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        for p in usable
    ]

    def inside(n: int, k: int) -> bool:
        return margin <= along[n][k] <= along[n][-1] - margin

    out = []
    for i, path in enumerate(usable):
        for j, tree in enumerate(trees):
            if j == i:
                continue
            dist, nearest = tree.query(path, distance_upper_bound=tol)
            for first, stop in true_runs(np.isfinite(dist)):
                for k in (first, stop - 1):
                    if inside(i, k) and inside(j, int(nearest[k])):
                        out.append(path[k])
    return np.array(out, np.float64).reshape(-1, 2)


def score_divergence(
    gt: SceneGroundTruth,
    result: PerceptionResult,
    found: Sequence[Departure] | None = None,
    overlap_widths: float | None = None,
) -> DivergenceScore:
    """Departures of the traces of ``result`` from their true cables (``found``, when they
    are known already), against its points. With ``overlap_widths`` (the analysis's overlap
    distance, in widths), also which departures any comparison of the traces could mark
    (module docstring)."""
    reach = CATCH_WIDTHS * gt.cable_width_px
    trees = [cKDTree(resample_polyline(c.path)) for c in gt.cables]
    found = departures(gt, result) if found is None else found
    later: list[np.ndarray] = []  # switches of wrong traces after their first departure
    first: list[np.ndarray] = []  # each departure's first switch (its point when none)
    for dep in found:
        switches = switch_points(gt, dep.trace_path, trees)
        first.append(switches[0] if len(switches) else dep.point)
        later.extend(p for p in switches[1:] if np.linalg.norm(p - dep.point) > reach)
    points = np.array([d.xy for d in result.divergence_points], np.float64).reshape(-1, 2)
    deps = np.array([d.point for d in found], np.float64).reshape(-1, 2)
    if len(deps) and len(points):
        d = np.linalg.norm(deps[:, None, :] - points[None, :, :], axis=2)
        caught = tuple(bool(c) for c in d.min(axis=1) <= reach)
        false = d.min(axis=0) > reach
    else:
        caught, false = (False,) * len(deps), np.ones(len(points), bool)
    at_switch = 0
    if false.any() and later:
        sw = np.array(later, np.float64)
        d = np.linalg.norm(sw[:, None, :] - points[false][None, :, :], axis=2)
        at_switch = int((d.min(axis=0) <= reach).sum())
    caught_at_switch = caught
    if len(first) and len(points):
        sw = np.array(first, np.float64).reshape(-1, 2)
        near = np.linalg.norm(sw[:, None, :] - points[None, :, :], axis=2).min(axis=1) <= reach
        caught_at_switch = tuple(bool(c or n) for c, n in zip(caught, near, strict=True))
    markable: tuple[bool, ...] = ()
    if overlap_widths is not None:
        marks = np.concatenate(
            [
                points,
                meetings_and_partings(
                    [t.path for t in result.traces], gt.cable_width_px, overlap_widths
                ),
            ]
        )
        markable = tuple(
            bool(len(marks)) and float(np.linalg.norm(marks - p, axis=1).min()) <= reach
            for p in deps
        )
    return DivergenceScore(
        caught,
        len(points),
        int(false.sum()),
        at_switch,
        caught_at_switch,
        markable,
        tuple(d.partner_wrong for d in found),
    )
