"""Where traces go wrong, by the kind of place: the crossing angle at each departure.

At a departure (:func:`app.evaluation.divergence_score.departures`: where a trace left its
true cable) the *angle* is the one between the true cable there and the nearest other true
stretch within ``CATCH_WIDTHS`` cable widths: another cable, or the same cable where it comes
back (farther than ``SELF_GAP_WIDTHS`` along it). A departure with no other stretch that near
has no angle: the trace lost an open cable. The bins tell the method's cases apart: below
30 degrees are the tangential crossings and side-by-side runs, ambiguous in the picture and
the Divergence Push's job; from 45 degrees on are steep crossings, which a tracer should pass.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from app.evaluation.divergence_score import (
    CATCH_WIDTHS,
    Departure,
    DivergenceScore,
    departures,
)
from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import resample_polyline
from app.perception.pipeline import PerceptionResult

#: Upper edges of the angle bins but the last, degrees; then "no other stretch near".
ANGLE_BIN_EDGES_DEG = (15.0, 30.0, 45.0)
BIN_NAMES = ("<15°", "15-30°", "30-45°", "≥45°", "none near")
#: A cable's own stretch counts as another one this many widths along it from the departure.
SELF_GAP_WIDTHS = 6.0
#: The tangent at a point is the chord over this many widths either side of it.
_TANGENT_WIDTHS = 1.5


def _tangent(path: np.ndarray, arc: np.ndarray, i: int, half_px: float) -> np.ndarray:
    lo = int(np.searchsorted(arc, arc[i] - half_px))
    hi = min(int(np.searchsorted(arc, arc[i] + half_px)), len(path) - 1)
    v = path[hi] - path[max(lo, 0)]
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else np.array([1.0, 0.0])


def _arc(path: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])


class _TrueStretches:
    """The scene's true cables, resampled, with their arc lengths and k-d trees (built once
    per scene)."""

    def __init__(self, gt: SceneGroundTruth) -> None:
        self.paths = [resample_polyline(np.asarray(c.path, np.float64)) for c in gt.cables]
        self.arcs = [_arc(p) for p in self.paths]
        self.trees = [cKDTree(p) for p in self.paths]


def _angle(gt: SceneGroundTruth, true: _TrueStretches, dep: Departure) -> float | None:
    """The crossing angle at ``dep`` in degrees (0-90), or None when no other true stretch
    lies within ``CATCH_WIDTHS`` widths of it."""
    w = gt.cable_width_px
    # The departure's own cable, resampled the way the trace ran along it.
    own = resample_polyline(np.asarray(dep.true_path, np.float64))
    own_arc = _arc(own)
    i_own = int(np.argmin(np.linalg.norm(own - dep.point, axis=1)))
    best: tuple[float, np.ndarray] | None = None
    for k in range(len(true.paths)):
        if k == dep.cable:
            path, arc, tree = own, own_arc, cKDTree(own)
        else:
            path, arc, tree = true.paths[k], true.arcs[k], true.trees[k]
        for j in tree.query_ball_point(dep.point, CATCH_WIDTHS * w):
            if k == dep.cable and abs(arc[j] - own_arc[i_own]) <= SELF_GAP_WIDTHS * w:
                continue
            d = float(np.linalg.norm(path[j] - dep.point))
            if best is None or d < best[0]:
                best = (d, _tangent(path, arc, j, _TANGENT_WIDTHS * w))
    if best is None:
        return None
    t_own = _tangent(own, own_arc, i_own, _TANGENT_WIDTHS * w)
    cos = min(1.0, abs(float(t_own @ best[1])))
    return float(np.degrees(np.arccos(cos)))


def departure_angles(
    gt: SceneGroundTruth, result: PerceptionResult, found: Sequence[Departure] | None = None
) -> list[float | None]:
    """The crossing angle at every departure of ``result``'s traces (``found``, when they are
    known already), in the same order (see the module)."""
    found = departures(gt, result) if found is None else found
    if not found:
        return []
    true = _TrueStretches(gt)
    return [_angle(gt, true, dep) for dep in found]


def caught_angles(angles: Sequence[float | None], score: DivergenceScore) -> list[float | None]:
    """Of ``angles`` (one per departure, as :func:`departure_angles` gives them), those of the
    departures ``score`` counts as caught by a divergence point."""
    return [a for a, hit in zip(angles, score.caught_flags, strict=True) if hit]


def angle_bin_counts(angles: Sequence[float | None]) -> tuple[int, ...]:
    """How many angles fall in each bin of ``BIN_NAMES``."""
    counts = [0] * len(BIN_NAMES)
    for a in angles:
        if a is None:
            counts[-1] += 1
        else:
            counts[int(np.searchsorted(ANGLE_BIN_EDGES_DEG, a, side="right"))] += 1
    return tuple(counts)
