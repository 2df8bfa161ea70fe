"""Ground truths made by hand for the evaluation tests: cables given as polylines."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.evaluation.ground_truth import SceneGroundTruth


def truth_of_paths(
    paths: Sequence[np.ndarray], cable_width_px: float, size: tuple[int, int]
) -> SceneGroundTruth:
    """A scene of ``size`` (width, height) whose cables run along ``paths`` (image pixels),
    10 px per cm, no hubs, each cable's connectors at its path's ends."""
    cables = [
        {
            "id": k,
            "path": np.asarray(p, float).tolist(),
            "connectors": [np.asarray(p[0], float).tolist(), np.asarray(p[-1], float).tolist()],
            "length_px": float(np.linalg.norm(np.diff(np.asarray(p, float), axis=0), axis=1).sum()),
        }
        for k, p in enumerate(paths)
    ]
    doc = {
        "width": size[0],
        "height": size[1],
        "px_per_cm": 10.0,
        "cable_width_px": cable_width_px,
        "cables": cables,
        "hubs": [],
        "crossings": 0,
        "tangential_crossings": 0,
    }
    return SceneGroundTruth.from_dict(doc)
