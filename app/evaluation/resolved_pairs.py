"""Whether the resolved pairs join the two ends of one true cable (phase 1's precision).

A pair (A, B) is resolved when the trace from A ends at B and the trace from B at A. That is
consistent, not necessarily right: where two cables touch and part, both traces can take the
same wrong branch, each ending at the other cable's far connector, and still meet each other.
The §3 metric sees only part of it (the pair's one path is right up to the swap), and the
robot acts on the pairs: a wrong resolved pair is a cable the tree believes done. This module
counts the resolved pairs whose two connectors are the two ends of one true cable.

Each found connector stands for the true cable end nearest to it, when one lies within the
metric's start radius (plugs on a hub sit about that far apart, so the nearest, not any end
in reach); a connector near no true end makes its pair wrong.
"""

from __future__ import annotations

import numpy as np

from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import start_radius_px
from app.perception.pipeline import PerceptionResult


def true_ends_of_connectors(
    gt: SceneGroundTruth, result: PerceptionResult
) -> dict[int, tuple[int, int] | None]:
    """For every found connector's id: (index of the true cable, 0 or 1 for its first or
    second end) of the true end nearest to it, or None when none lies within the start
    radius."""
    ends = [(k, e) for k in range(len(gt.cables)) for e in (0, 1)]
    xy = np.array(
        [gt.cables[k].path[0] if e == 0 else gt.cables[k].path[-1] for k, e in ends], np.float64
    ).reshape(-1, 2)
    r = start_radius_px(gt.cable_width_px, gt.px_per_cm)
    out: dict[int, tuple[int, int] | None] = {}
    for c in result.connectors:
        if not ends:
            out[c.id] = None
            continue
        d = np.linalg.norm(xy - np.asarray(c.xy, np.float64), axis=1)
        i = int(np.argmin(d))
        out[c.id] = ends[i] if d[i] <= r else None
    return out


def resolved_pairs_right(gt: SceneGroundTruth, result: PerceptionResult) -> tuple[int, int]:
    """(resolved pairs that join the two ends of one true cable, resolved pairs)."""
    ends = true_ends_of_connectors(gt, result)
    right = total = 0
    for cable in result.cables:
        if not cable.resolved:
            continue
        total += 1
        a, b = cable.connectors
        ea, eb = ends.get(a), ends.get(b) if b is not None else None
        right += int(ea is not None and eb is not None and ea[0] == eb[0] and ea[1] != eb[1])
    return right, total
