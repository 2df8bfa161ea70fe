"""Ground truth of simulated scenes: our reader loads it and it matches the picture."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from app.evaluation.ground_truth import SceneGroundTruth, load_ground_truth

from .conftest import Scene


def _inside(points: np.ndarray, polygon: np.ndarray, margin: float) -> np.ndarray:
    poly = np.asarray(polygon, dtype=np.float32).reshape(-1, 1, 2)
    return np.array(
        [cv2.pointPolygonTest(poly, (float(x), float(y)), True) > margin for x, y in points]
    )


def test_ground_truth_loads_with_our_reader(tier1: Scene, tmp_path: Path) -> None:
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(tier1.gt))
    gt = load_ground_truth(path)
    assert len(gt.cables) == len(SceneGroundTruth.from_dict(tier1.gt).cables) == 2
    assert (gt.width, gt.height, gt.tier, gt.seed) == (1920, 1080, 1, 0)
    assert gt.px_per_cm == 18.0 and abs(gt.cable_width_px - 7.2) < 1e-6
    assert len(gt.hubs) == 2 and gt.crossings > 0
    for cable in gt.cables:
        steps = np.linalg.norm(np.diff(cable.path, axis=0), axis=1)
        assert steps.max() <= 2.0
        assert np.allclose(cable.path[0], cable.connectors[0])
        assert np.allclose(cable.path[-1], cable.connectors[1])
        left, right = sorted(gt.hubs)
        assert abs(cable.path[0][0] - left[2]) < 3  # first connector: the left hub's edge
        assert abs(cable.path[-1][0] - right[0]) < 3


def test_paths_lie_on_bright_cable_pixels(tier1: Scene) -> None:
    grey = cv2.cvtColor(tier1.image, cv2.COLOR_RGB2GRAY)
    table = np.median(grey)
    plug_px = tier1.world.cell.hubs.plug_length_m * 100 * tier1.gt["px_per_cm"] + 3
    for cable in tier1.gt["cables"]:
        path = np.array(cable["path"])
        arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        free = (arc > plug_px) & (arc < arc[-1] - plug_px)  # not under the plugs
        xy = np.rint(path[free]).astype(int)
        values = grey[xy[:, 1], xy[:, 0]]
        assert np.mean(values > table + 120) > 0.99


def test_objects_hide_cables_in_the_image_but_not_in_the_paths(cluttered: Scene) -> None:
    assert 3 <= len(cluttered.gt["objects"]) <= 4
    hidden = 0
    for obj in cluttered.gt["objects"]:
        for cable in cluttered.gt["cables"]:
            path = np.array(cable["path"])
            under = path[_inside(path, obj["polygon"], 3.0)]
            xy = np.rint(under).astype(int)
            pixels = cluttered.image[xy[:, 1], xy[:, 0]].astype(int)
            # what the camera sees there is the object (soft colour), not a white cable
            assert np.all(pixels.max(axis=1) - pixels.min(axis=1) > 25)
            hidden += len(under)
    assert hidden > 20
    for cable in cluttered.gt["cables"]:
        steps = np.linalg.norm(np.diff(np.array(cable["path"]), axis=0), axis=1)
        assert steps.max() <= 2.0  # the path runs on, unbroken, under the objects
