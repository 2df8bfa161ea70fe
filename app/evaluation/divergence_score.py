"""How well the divergence points mark where traces go wrong (issue 3's measure).

For every trace that starts at a true cable end but does not follow its cable to the end, the
*departure* is the point of the true cable where the trace left it (the end of the prefix the
§3 walk credits). A departure is *caught* when a divergence point lies within
``3 * cable_width_px`` of it. A divergence point is *false* when no departure lies that near.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import followed_length, start_radius_px
from app.perception.pipeline import PerceptionResult

CATCH_WIDTHS = 3.0


@dataclass(frozen=True)
class DivergenceScore:
    departures: int  # traces that left their cable
    caught: int  # of those, with a divergence point within CATCH_WIDTHS widths
    points: int  # divergence points reported
    false_points: int  # of those, with no departure within CATCH_WIDTHS widths


def _point_at_length(path: np.ndarray, length: float) -> np.ndarray:
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(steps)])
    return path[min(int(np.searchsorted(cum, length)), len(path) - 1)]


def score_divergence(gt: SceneGroundTruth, result: PerceptionResult) -> DivergenceScore:
    """Departures of the traces of ``result`` from their true cables, against its points."""
    r_start = start_radius_px(gt.cable_width_px, gt.px_per_cm)
    departures = []
    for trace in result.traces:
        if len(trace.path) < 2:
            continue
        start = trace.path[0]
        ends = [(c, rev) for c in gt.cables for rev in (False, True)]
        dists = [np.linalg.norm((c.path[-1] if rev else c.path[0]) - start) for c, rev in ends]
        k = int(np.argmin(dists)) if dists else -1
        if k < 0 or dists[k] > r_start:
            continue
        cable, rev = ends[k]
        true_path = cable.path[::-1] if rev else cable.path
        length = float(np.linalg.norm(np.diff(true_path, axis=0), axis=1).sum())
        followed = followed_length(true_path, trace.path, gt.cable_width_px, gt.px_per_cm)
        if followed < 0.98 * length:
            departures.append(_point_at_length(true_path, followed))
    points = np.array([d.xy for d in result.divergence_points], np.float64).reshape(-1, 2)
    reach = CATCH_WIDTHS * gt.cable_width_px
    deps = np.array(departures, np.float64).reshape(-1, 2)
    if len(deps) and len(points):
        d = np.linalg.norm(deps[:, None, :] - points[None, :, :], axis=2)
        caught = int((d.min(axis=1) <= reach).sum())
        false_points = int((d.min(axis=0) > reach).sum())
    else:
        caught, false_points = 0, len(points)
    return DivergenceScore(len(deps), caught, len(points), false_points)
