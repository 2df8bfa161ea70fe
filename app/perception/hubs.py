"""Hub detection: dark rectangles, much wider than a cable, found in the image alone.

Hubs are darker than the table whatever the cables' polarity. The stage smooths the working grey
image, keeps what is darker than the table's local brightness by more than the noise and the
table's own texture allow (a blotchy or patterned table has dark patches of its own),
removes everything cable-thin (and, on a light table, the dark cables themselves) with an opening
a few cable widths wide, and keeps components shaped like a hub: rectangular, with a short side
of several cable widths, a bounded aspect ratio, a bounded share of the image, and a sharp
edge (the table is back to its own brightness just outside it).
"""

from __future__ import annotations

import logging

import cv2
import numpy as np

from app.config import HubConfig
from app.perception.segmentation import CableMask, table_background
from app.perception.types import Hub

logger = logging.getLogger(__name__)


# Just outside a hub the table is back to its own brightness: the median darkness of a ring
# around the hub's box, from a half to two cable widths out, is at most this share of the hub's.
# A dark patch of a blotchy table fades out slowly and fails.
_RING_DARKNESS_SHARE = 0.3


def _sharp_edged(
    darkness: np.ndarray,
    cable_mask: np.ndarray,
    center: tuple[float, float],
    size: tuple[float, float],
    angle: float,
    level: float,
    width: float,
) -> bool:
    """Does the dark box end in a step, as a hub does, rather than fade out like a blotch?"""
    h, w = darkness.shape
    outer = cv2.boxPoints((center, (size[0] + 4 * width, size[1] + 4 * width), angle))
    x0, y0 = np.maximum(np.floor(outer.min(axis=0)).astype(int), 0)
    x1, y1 = np.minimum(np.ceil(outer.max(axis=0)).astype(int) + 1, (w, h))
    if x1 <= x0 or y1 <= y0:
        return True

    def box_mask(grow: float) -> np.ndarray:
        m = np.zeros((y1 - y0, x1 - x0), np.uint8)
        corners = cv2.boxPoints((center, (size[0] + 2 * grow, size[1] + 2 * grow), angle))
        cv2.fillPoly(m, [np.round(corners - (x0, y0)).astype(np.int32)], 1)
        return m > 0

    ring = box_mask(2.0 * width) & ~box_mask(0.5 * width) & (cable_mask[y0:y1, x0:x1] == 0)
    if not ring.any():
        return True
    return float(np.median(darkness[y0:y1, x0:x1][ring])) <= _RING_DARKNESS_SHARE * level


def detect_hubs(seg: CableMask, cfg: HubConfig) -> list[Hub]:
    """Find the hubs in a segmented image; an empty list when there are none."""
    if seg.is_empty:
        return []
    w = seg.width_work
    smooth = cv2.GaussianBlur(seg.gray_work, (0, 0), max(0.5, 0.5 * w))
    noise = seg.noise / max(1.0, 2.0 * np.sqrt(np.pi) * 0.5 * w)
    # The table's brightness over windows several hubs wide, so that a hub cannot pull it down.
    darkness = table_background(seg.gray_work, window_fraction=0.25) - smooth
    # How much the bare table itself varies after the same smoothing: a robust spread of the
    # darkness off the cables (hubs are too small a share of the picture to move it).
    table = darkness[seg.mask == 0]
    spread = 1.4826 * float(np.median(np.abs(table - np.median(table)))) if table.size else 0.0
    thr = max(cfg.min_darkness_noise_ratio * max(noise, spread), 2.0)
    dark = (darkness > thr).astype(np.uint8)
    dark[seg.mask > 0] = 0
    k = max(3, int(round(0.5 * cfg.min_short_side_widths * w)) | 1)
    dark = cv2.morphologyEx(dark, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
    h_img, w_img = dark.shape
    hubs: list[Hub] = []
    for i in range(1, n):
        area = float(stats[i, cv2.CC_STAT_AREA])
        if area > cfg.max_area_fraction * h_img * w_img:
            continue
        x, y, bw, bh = (int(v) for v in stats[i, :4])
        inside = labels[y : y + bh, x : x + bw] == i
        # The hub's edge is where darkness falls to half the hub's own (soft shadows and blur
        # spread the first, noise-level mask beyond it).
        level = float(np.median(darkness[y : y + bh, x : x + bw][inside]))
        core = (darkness[y : y + bh, x : x + bw] > 0.5 * level) & inside
        ys, xs = np.nonzero(core)
        if len(xs) < 3:
            continue
        area = float(len(xs))
        pts = np.stack([xs + x, ys + y], axis=1).astype(np.float32)
        (cx, cy), (rw, rh), angle = cv2.minAreaRect(pts)
        short, long_ = sorted((rw + 1.0, rh + 1.0))
        if short < cfg.min_short_side_widths * w or long_ / short > cfg.max_aspect_ratio:
            continue
        if area / (short * long_) < cfg.min_rectangularity:
            continue
        if not _sharp_edged(darkness, seg.mask, (cx, cy), (rw + 1.0, rh + 1.0), angle, level, w):
            continue
        corners_work = cv2.boxPoints(((cx, cy), (rw + 1.0, rh + 1.0), angle))
        hubs.append(
            Hub(
                id=len(hubs),
                corners=seg.to_image(corners_work),
                darkness=level,
            )
        )
    # Stable order: left to right, then top to bottom.
    hubs.sort(key=lambda hb: (float(hb.corners[:, 0].mean()), float(hb.corners[:, 1].mean())))
    hubs = [Hub(id=i, corners=hb.corners, darkness=hb.darkness) for i, hb in enumerate(hubs)]
    logger.debug("hubs: %d found", len(hubs))
    return hubs
