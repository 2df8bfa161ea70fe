"""The ground-truth picture of a scene: its image with each true cable centreline in its own
colour (hidden parts included), the connectors, the hubs' boxes and the objects' outlines, for
checking by eye that a scene's ground truth (CONTRACTS.md §2) lines up with its image."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from app.output.overlay import palette


def draw_ground_truth(rgb: np.ndarray, gt: dict[str, Any]) -> np.ndarray:
    """Return an RGB uint8 copy of ``rgb`` with the ground truth ``gt`` drawn over it."""
    h, w = rgb.shape[:2]
    out = (rgb.astype(np.float32) * 0.6 + 30).clip(0, 255).astype(np.uint8)
    unit = max(1.0, min(h, w) / 1080.0)
    line = max(1, int(round(2 * unit)))
    for box in gt.get("hubs", []):
        x0, y0, x1, y1 = (int(round(v)) for v in box)
        cv2.rectangle(out, (x0, y0), (x1, y1), (90, 160, 255), line, cv2.LINE_AA)
    for obj in gt.get("objects", []):
        poly = np.round(np.asarray(obj["polygon"], np.float64)).astype(np.int32)
        if len(poly) >= 3:
            cv2.polylines(out, [poly.reshape(-1, 1, 2)], True, (255, 255, 255), line, cv2.LINE_AA)
    cables = gt.get("cables", [])
    for cable, colour in zip(cables, palette(max(1, len(cables))), strict=False):
        path = np.round(np.asarray(cable["path"], np.float64)).astype(np.int32)
        if len(path) >= 2:
            cv2.polylines(out, [path.reshape(-1, 1, 2)], False, colour, line, cv2.LINE_AA)
        for k, end in enumerate(cable.get("connectors", [])):
            xy = tuple(int(round(v)) for v in end)
            cv2.circle(out, xy, int(6 * unit), colour, -1 if k == 0 else line, cv2.LINE_AA)
    return out
