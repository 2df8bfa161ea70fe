"""Hub detection: dark rectangles, much wider than a cable, found in the image alone.

Hubs are darker than the table whatever the cables' polarity. The stage smooths the working grey
image, keeps what is darker than the table's local brightness by more than the noise allows,
removes everything cable-thin (and, on a light table, the dark cables themselves) with an opening
a few cable widths wide, and keeps components shaped like a hub: rectangular, with a short side
of several cable widths, a bounded aspect ratio and a bounded share of the image.
"""

from __future__ import annotations

import logging

import cv2
import numpy as np

from app.config import HubConfig
from app.perception.segmentation import CableMask, table_background
from app.perception.types import Hub

logger = logging.getLogger(__name__)


def detect_hubs(seg: CableMask, cfg: HubConfig) -> list[Hub]:
    """Find the hubs in a segmented image; an empty list when there are none."""
    if seg.is_empty:
        return []
    w = seg.width_work
    smooth = cv2.GaussianBlur(seg.gray_work, (0, 0), max(0.5, 0.5 * w))
    noise = seg.noise / max(1.0, 2.0 * np.sqrt(np.pi) * 0.5 * w)
    # The table's brightness over windows several hubs wide, so that a hub cannot pull it down.
    darkness = table_background(seg.gray_work, window_fraction=0.25) - smooth
    thr = max(cfg.min_darkness_noise_ratio * noise, 2.0)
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
