"""Intermediate pictures for ``run.py trace --debug``: the cable mask, the Cable Distance
Transform D_c as a colour map, and its ridges (the set R the pushes start on), each at the
input image's size so that they overlay it pixel for pixel."""

from __future__ import annotations

import cv2
import numpy as np

from app.config import PlanConfig
from app.perception.cable_distance import CableDistance

# D_c is shown up to this many cable widths; farther is all the same colour.
_SHOWN_WIDTHS = 12.0


def _to_image_size(work: np.ndarray, size: tuple[int, int], nearest: bool) -> np.ndarray:
    interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
    return cv2.resize(work, size, interpolation=interp)


def distance_picture(cdt: CableDistance, cable_width_px: float) -> np.ndarray:
    """D_c as an RGB uint8 colour map (dark: on a cable; bright: far from every cable)."""
    w, h = cdt.image_size
    if cdt.is_empty:
        return np.zeros((h, w, 3), np.uint8)
    span = max(_SHOWN_WIDTHS * cable_width_px, 1.0)
    grey = (np.clip(cdt.dist / span, 0.0, 1.0) * 255).astype(np.uint8)
    colour = cv2.applyColorMap(_to_image_size(grey, (w, h), nearest=False), cv2.COLORMAP_VIRIDIS)
    return cv2.cvtColor(colour, cv2.COLOR_BGR2RGB)


def ridge_picture(cdt: CableDistance, cfg: PlanConfig) -> np.ndarray:
    """The ridge set of D_c over the whole image, boolean, at the image's size."""
    w, h = cdt.image_size
    ridges = cdt.ridge_image(cfg).mask.astype(np.uint8)
    return _to_image_size(ridges, (w, h), nearest=True).astype(bool)
