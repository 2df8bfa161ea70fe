"""The CONTRACTS.md §3 metric: percent of true cable length correctly traced.

For each true cable C (resampled every 2 px, length L_C) and each predicted path Q (resampled
every 2 px), with ``r_start = max(3 * cable_width_px, 1.5 * px_per_cm)`` and
``tol = max(cable_width_px, 5)``:

1. Q *starts at an end* of C when Q's first point lies within ``r_start`` of that end.
2. Walking along Q from its start, each point is matched to the nearest sample of C inside a
   forward window; it matches when that sample lies within ``tol``. The walk stops after 4
   consecutive unmatched points. The followed length is C's arc length up to the furthest
   matched sample.
3. C's credit is ``min(L_C, best followed from the first end + best from the second end)``.
4. The scene score is ``100 * sum(credit) / sum(L_C)``.

Choices where §3 leaves room (all fixed here, so every benchmark uses the same rule):

- *Ends* of C are the first and last points of its ground-truth ``path`` (which §2 orders from
  the first connector to the second), not the ``connectors`` field.
- Resampling is uniform in arc length with ``ceil(length / 2)`` equal steps (each <= 2 px),
  keeping both ends. L_C is the arc length of the resampled C, so a path that follows C to its
  last sample earns exactly L_C. Distances are to C's samples (at most 1 px more than to the
  polyline).
- The window, once something matched, spans from ``BACK_SAMPLES`` (2) samples behind the
  furthest matched sample to ``ahead_px = 3 * tol`` of arc length ahead of it (that is
  3 cable widths once the cable is at least 5 px wide; never less than 15 px, so the walk can
  pick C up again after its 4 tolerated misses = 8 px). It is anchored at the *furthest*
  match, so a path cannot creep backwards along C, nor jump to a later loop of C that passes
  nearby.
- The start of the walk: Q may begin up to ``r_start`` (> ``tol``) from the end. Until the
  first match, the window is C's first ``r_start + ahead_px`` of arc length, and Q points that
  lie within ``r_start`` of the end are neither matches nor misses. So a path that starts 20 px
  off the connector and then follows the cable gets full credit, while one that never comes
  within ``tol`` of C leaves the ``r_start`` disc, misses 4 times and earns 0. Credit is the
  arc length from C's end, not from where Q first touched it.
- A path with fewer than 2 points earns no credit and cannot make a pair; it counts in
  ``n_predicted`` and is hallucinated unless its only point is within ``r_start`` of a true end.
  An empty path is hallucinated.
- A path can start at both ends of a short or looped cable (both within ``r_start``); it is
  then walked from each and C's credit is still capped at L_C.
- A connector pair is correct when one path starting at one end follows >= 98% of L_C and its
  last point lies within ``r_start`` of the other end.
- A scene with no true cables scores 100% (nothing to trace); its predictions are then all
  hallucinated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from app.evaluation.ground_truth import SceneGroundTruth

STEP_PX = 2.0
"""Resampling step for true and predicted paths."""
MAX_MISSES = 4
"""Consecutive unmatched points that end a walk."""
BACK_SAMPLES = 2
"""How many samples behind the furthest match the window reaches."""
AHEAD_TOLS = 3.0
"""Window reach ahead of the furthest match, in units of ``tol`` (3 cable widths)."""
FULL_FRACTION = 0.98
"""Share of L_C that counts as fully traced."""


@dataclass(frozen=True)
class CableScore:
    """How well one true cable was traced."""

    cable_id: int
    length_px: float
    """L_C: arc length of the resampled true path."""
    followed_from_first_px: float
    """Best followed length over the paths that start at the cable's first end."""
    followed_from_second_px: float
    """Best followed length over the paths that start at its second end."""
    credit_px: float
    fully_correct: bool
    pair_correct: bool


@dataclass(frozen=True)
class SceneScore:
    """The §3 score of one scene."""

    percent_correct: float
    cables: tuple[CableScore, ...]
    cables_fully_correct: int
    pairs_correct: int
    hallucinated: int
    n_predicted: int

    def to_dict(self) -> dict:
        """A JSON-ready dict (plain floats, ints and bools)."""
        return {
            "percent_correct": float(self.percent_correct),
            "cables_fully_correct": int(self.cables_fully_correct),
            "pairs_correct": int(self.pairs_correct),
            "hallucinated": int(self.hallucinated),
            "n_predicted": int(self.n_predicted),
            "cables": [asdict(c) for c in self.cables],
        }


def start_radius_px(cable_width_px: float, px_per_cm: float) -> float:
    """``r_start``: how near a true end a path's first point must lie to start there."""
    return max(3.0 * cable_width_px, 1.5 * px_per_cm)


def match_tolerance_px(cable_width_px: float) -> float:
    """``tol``: how near C a path point must lie to match."""
    return max(cable_width_px, 5.0)


def resample_polyline(path: np.ndarray, step_px: float = STEP_PX) -> np.ndarray:
    """Resample a polyline uniformly in arc length, keeping both ends.

    The result has ``ceil(length / step_px) + 1`` points, equally spaced by at most
    ``step_px`` along the input. Repeated points are dropped first. A path of zero length
    gives its single point; an empty path gives an empty (0, 2) array.

    Raises:
        ValueError: ``path`` is not an (N, 2) array of finite numbers, or ``step_px <= 0``.
    """
    if not step_px > 0:
        raise ValueError(f"step_px must be > 0, got {step_px!r}")
    points = _as_points(path, "path")
    if len(points) == 0:
        return points.copy()
    seg = np.hypot(*np.diff(points, axis=0).T)
    keep = np.concatenate(([True], seg > 0))
    points, seg = points[keep], seg[seg > 0]
    if len(points) == 1:
        return points.copy()
    s = np.concatenate(([0.0], np.cumsum(seg)))
    n_steps = max(1, math.ceil(s[-1] / step_px - 1e-9))
    t = np.linspace(0.0, s[-1], n_steps + 1)
    out = np.column_stack((np.interp(t, s, points[:, 0]), np.interp(t, s, points[:, 1])))
    out[0], out[-1] = points[0], points[-1]
    return out


def followed_length(
    true_path: np.ndarray, predicted: np.ndarray, cable_width_px: float, px_per_cm: float
) -> float:
    """§3 step 2: the arc length of ``true_path``, from ``true_path[0]``, that ``predicted``
    traces in order before leaving it.

    Whether ``predicted`` starts at ``true_path[0]`` is not checked here (a path that starts
    far away simply earns ~0); :func:`score_scene` does that check.
    """
    true_c = resample_polyline(true_path)
    q = resample_polyline(predicted)
    if len(true_c) < 2 or len(q) < 2:
        return 0.0
    return _walk(_TrueSamples(true_c), q, cable_width_px, px_per_cm)


def score_scene(gt: SceneGroundTruth, predicted: Sequence[np.ndarray]) -> SceneScore:
    """Score a scene's predicted paths (``traces.json`` ``cables[].path``) against its truth.

    Raises:
        ValueError: a predicted path is not an (N, 2) array of finite numbers.
    """
    r_start = start_radius_px(gt.cable_width_px, gt.px_per_cm)
    raw = [_as_points(p, f"predicted[{i}]") for i, p in enumerate(predicted)]
    paths = [resample_polyline(p) if len(p) >= 2 else p for p in raw]

    trues = [_TrueSamples(resample_polyline(c.path)) for c in gt.cables]
    reverses = [t.reversed() for t in trues]
    if trues:
        ends = np.array([[t.forward[0], t.forward[-1]] for t in trues])  # (n_cables, 2, 2)
    else:
        ends = np.zeros((0, 2, 2))

    hallucinated = 0
    for q in paths:
        if len(q) == 0:
            hallucinated += 1
            continue
        d = np.hypot(*(ends - q[0]).transpose(2, 0, 1))
        if not np.any(d <= r_start):
            hallucinated += 1

    scores: list[CableScore] = []
    for cable, true, reverse in zip(gt.cables, trues, reverses, strict=True):
        best = [0.0, 0.0]
        pair = False
        for q in paths:
            if len(q) < 2:
                continue
            for end, samples in ((0, true), (1, reverse)):
                if math.dist(q[0], samples.forward[0]) > r_start:
                    continue
                followed = _walk(samples, q, gt.cable_width_px, gt.px_per_cm)
                best[end] = max(best[end], followed)
                if (
                    followed >= FULL_FRACTION * true.length
                    and math.dist(q[-1], samples.forward[-1]) <= r_start
                ):
                    pair = True
        credit = min(true.length, best[0] + best[1])
        scores.append(
            CableScore(
                cable_id=cable.id,
                length_px=true.length,
                followed_from_first_px=best[0],
                followed_from_second_px=best[1],
                credit_px=credit,
                fully_correct=credit >= FULL_FRACTION * true.length,
                pair_correct=pair,
            )
        )

    total = sum(t.length for t in trues)
    # Each credit is capped at its L_C; min() only absorbs floating-point rounding.
    percent = min(100.0, 100.0 * sum(s.credit_px for s in scores) / total) if total > 0 else 100.0
    return SceneScore(
        percent_correct=percent,
        cables=tuple(scores),
        cables_fully_correct=sum(s.fully_correct for s in scores),
        pairs_correct=sum(s.pair_correct for s in scores),
        hallucinated=hallucinated,
        n_predicted=len(paths),
    )


# --------------------------------------------------------------------------------------------
# internals


class _TrueSamples:
    """A resampled true path with its cumulative arc length, walked from ``forward[0]``."""

    def __init__(self, forward: np.ndarray) -> None:
        self.forward = forward
        self.x = np.ascontiguousarray(forward[:, 0])
        self.y = np.ascontiguousarray(forward[:, 1])
        seg = np.hypot(*np.diff(forward, axis=0).T)
        self.arc = np.concatenate(([0.0], np.cumsum(seg)))
        self.length = float(self.arc[-1])

    def reversed(self) -> _TrueSamples:
        """The same cable walked from its other end."""
        return _TrueSamples(self.forward[::-1].copy())


def _walk(true: _TrueSamples, q: np.ndarray, cable_width_px: float, px_per_cm: float) -> float:
    """The followed length of resampled path ``q`` along ``true`` (see the module docstring)."""
    n = len(true.x)
    if n < 2 or len(q) < 2:
        return 0.0
    tol2 = match_tolerance_px(cable_width_px) ** 2
    r_start = start_radius_px(cable_width_px, px_per_cm)
    r_start2 = r_start * r_start
    ahead_px = AHEAD_TOLS * math.sqrt(tol2)
    spacing = true.length / (n - 1)
    ahead = max(1, math.ceil(ahead_px / spacing))
    first_hi = int(np.searchsorted(true.arc, r_start + ahead_px, side="right"))
    end_x, end_y = float(true.x[0]), float(true.y[0])
    xs, ys = true.x, true.y

    furthest = -1
    misses = 0
    for qx, qy in q.tolist():
        if furthest < 0:
            lo, hi = 0, first_hi
        else:
            lo, hi = max(0, furthest - BACK_SAMPLES), min(n, furthest + ahead + 1)
        d2 = (xs[lo:hi] - qx) ** 2 + (ys[lo:hi] - qy) ** 2
        j = int(d2.argmin())
        if d2[j] <= tol2:
            furthest = max(furthest, lo + j)
            misses = 0
        elif furthest < 0 and (qx - end_x) ** 2 + (qy - end_y) ** 2 <= r_start2:
            misses = 0  # still approaching C from a start off the connector
        else:
            misses += 1
            if misses >= MAX_MISSES:
                break
    return float(true.arc[furthest]) if furthest >= 0 else 0.0


def _as_points(path: np.ndarray, name: str) -> np.ndarray:
    """``path`` as a finite (N, 2) float array (N may be 0)."""
    points = np.asarray(path, dtype=float)
    if points.size == 0:
        return points.reshape(0, 2)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"{name} must be an (N, 2) array of [x, y] points, got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError(f"{name} holds non-finite coordinates")
    return points
