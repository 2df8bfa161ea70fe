"""Hub detection: dark rectangles, much wider than a cable, found in the image alone.

Hubs are darker than the table whatever the cables' polarity. The stage smooths the working grey
image and measures how much darker than the table's broad brightness each pixel is. It then
thresholds that darkness at a climbing series of levels, from just above the noise: on a busy
table a hub merges with the dark patches around it at a low level and stands alone, with its
own shape, at a higher one. At each level an opening a few cable widths wide removes everything
cable-thin (and, on a light table, the dark cables themselves), and the components shaped like
a hub are kept:

* rectangular, with a short side of several cable widths, a bounded aspect ratio and a bounded
  share of the image;
* darker than the bare table's own spread of darkness (a blotchy or patterned table has dark
  patches of its own);
* flat: most of it nearly as dark as its darkest part (a blotch is darkest in its middle);
* with a sharp edge: the table is back to its own brightness just outside it, on at least
  three sides (a patch of table walled in by cables is not a hub).

One hub found at several levels keeps the fullest of its nearly most rectangular outlines.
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
# Cables enter a hub at a few plugs: on at least three of its four sides, at least this share
# of that ring is table, not cable.
_MIN_RING_TABLE_SHARE = 0.5

# A hub is a flat dark box: at least _MIN_PLATEAU_SHARE of its pixels are no brighter than its
# darkest tenth by more than _PLATEAU_TOLERANCE of its contrast with the table.
_PLATEAU_TOLERANCE = 0.2
_MIN_PLATEAU_SHARE = 0.6

# Of the outlines of one hub at several thresholds, the fullest within this much of the most
# rectangular one's rectangularity is its box.
_RECTANGULARITY_SLACK = 0.05

# A hub's median darkness is at least this many times the spread of the bare table's.
_MIN_LEVEL_SPREAD_RATIO = 1.5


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
        return False

    def box_mask(grow: float) -> np.ndarray:
        m = np.zeros((y1 - y0, x1 - x0), np.uint8)
        corners = cv2.boxPoints((center, (size[0] + 2 * grow, size[1] + 2 * grow), angle))
        cv2.fillPoly(m, [np.round(corners - (x0, y0)).astype(np.int32)], 1)
        return m > 0

    around = box_mask(2.0 * width) & ~box_mask(0.5 * width)
    table = cable_mask[y0:y1, x0:x1] == 0
    ring = around & table
    if _sides_on_table(around, table, center, angle, (x0, y0)) < 3:
        return False  # walled in by cables: bare table inside a cable loop, not a hub
    return float(np.median(darkness[y0:y1, x0:x1][ring])) <= _RING_DARKNESS_SHARE * level


def _sides_on_table(
    around: np.ndarray,
    table: np.ndarray,
    center: tuple[float, float],
    angle: float,
    origin: tuple[int, int],
) -> int:
    """Of the four sides of the ring ``around`` a box, how many are mostly bare table."""
    ys, xs = np.nonzero(around)
    if len(xs) == 0:
        return 4
    a = np.deg2rad(angle)
    dx, dy = xs + origin[0] - center[0], ys + origin[1] - center[1]
    u = dx * np.cos(a) + dy * np.sin(a)
    v = -dx * np.sin(a) + dy * np.cos(a)
    # Which side: the one the pixel lies beyond, by its own half-extent on each axis.
    su, sv = u / max(np.abs(u).max(), 1e-9), v / max(np.abs(v).max(), 1e-9)
    side = np.where(np.abs(su) >= np.abs(sv), np.where(su > 0, 0, 1), np.where(sv > 0, 2, 3))
    on_table = table[ys, xs]
    # A side beyond the image's border is not one walled in by cables.
    return sum(
        1
        for k in range(4)
        if not (side == k).any() or on_table[side == k].mean() >= _MIN_RING_TABLE_SHARE
    )


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Does either box hold the other's centre?"""
    return any(
        cv2.pointPolygonTest(p, tuple(float(v) for v in q.mean(axis=0)), False) >= 0
        for p, q in ((a, b), (b, a))
    )


def _thresholds(floor: float, top: float, ratio: float = 1.4) -> list[float]:
    """Darkness thresholds from ``floor`` up to just below ``top``, each ``ratio`` times the
    last."""
    levels = []
    t = floor
    while t < top:
        levels.append(t)
        t *= ratio
    return levels


def _hub_shaped(
    dark: np.ndarray,
    brightness: np.ndarray,
    darkness: np.ndarray,
    cable_mask: np.ndarray,
    table_spread: float,
    cfg: HubConfig,
    w: float,
) -> list[tuple[np.ndarray, float, float]]:
    """The components of ``dark`` shaped like a hub: (box corners, median darkness,
    rectangularity) each.

    Shaped like a hub: a rectangle of bounded size and aspect, darker than the table's own
    spread of brightness, flat (most of it nearly as dark as its darkest part, where a blotch
    of a patterned table peaks in its middle) and ending in a sharp edge."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
    h_img, w_img = dark.shape
    found = []
    for i in range(1, n):
        area = float(stats[i, cv2.CC_STAT_AREA])
        if area > cfg.max_area_fraction * h_img * w_img:
            continue
        x, y, bw, bh = (int(v) for v in stats[i, :4])
        if min(bw, bh) < cfg.min_short_side_widths * w:
            continue
        inside = labels[y : y + bh, x : x + bw] == i
        # The hub's edge is where darkness falls to half the hub's own (soft shadows and blur
        # spread the first, noise-level mask beyond it).
        level = float(np.median(darkness[y : y + bh, x : x + bw][inside]))
        core = (darkness[y : y + bh, x : x + bw] > 0.5 * level) & inside
        area = float(np.count_nonzero(core))
        if area < 3:
            continue
        # The outlines' pixels have the same convex hull as all the core's, and are far fewer.
        outlines, _ = cv2.findContours(
            core.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(x, y)
        )
        (cx, cy), (rw, rh), angle = cv2.minAreaRect(np.concatenate(outlines))
        short, long_ = sorted((rw + 1.0, rh + 1.0))
        if short < cfg.min_short_side_widths * w or long_ / short > cfg.max_aspect_ratio:
            continue
        if area / (short * long_) < cfg.min_rectangularity:
            continue
        if level < _MIN_LEVEL_SPREAD_RATIO * table_spread:
            continue  # no darker than the table's own patches
        shade = brightness[y : y + bh, x : x + bw][core]
        darkest = float(np.percentile(shade, 10))
        if float(np.mean(shade <= darkest + _PLATEAU_TOLERANCE * level)) < _MIN_PLATEAU_SHARE:
            continue  # darkest in the middle and fading out: a blotch, not a flat box
        if not _sharp_edged(darkness, cable_mask, (cx, cy), (rw + 1.0, rh + 1.0), angle, level, w):
            continue
        box = cv2.boxPoints(((cx, cy), (rw + 1.0, rh + 1.0), angle)).astype(np.float32)
        found.append((box, level, area / (short * long_)))
    return found


def smoothed_gray(seg: CableMask) -> np.ndarray:
    """The working grey image smoothed over half a cable width: how hub darkness is read."""
    return cv2.GaussianBlur(seg.gray_work, (0, 0), max(0.5, 0.5 * seg.width_work))


def detect_hubs(seg: CableMask, cfg: HubConfig) -> list[Hub]:
    """Find the hubs in a segmented image; an empty list when there are none."""
    if seg.is_empty:
        return []
    w = seg.width_work
    smooth = smoothed_gray(seg)
    noise = seg.noise / max(1.0, 2.0 * np.sqrt(np.pi) * 0.5 * w)
    # The table's brightness over windows several hubs wide, so that a hub cannot pull it down.
    darkness = table_background(seg.gray_work, window_fraction=0.25) - smooth
    # How much the bare table itself varies after the same smoothing: a robust spread of the
    # darkness off the cables (hubs are too small a share of the picture to move it).
    table = darkness[seg.mask == 0]
    spread = 1.4826 * float(np.median(np.abs(table - np.median(table)))) if table.size else 0.0
    floor = max(cfg.min_darkness_noise_ratio * noise, 2.0)
    off_cable = darkness.copy()
    off_cable[seg.mask > 0] = 0.0
    k = max(3, int(round(0.5 * cfg.min_short_side_widths * w)) | 1)
    opening = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    # The table's own spread sets no first threshold: on a busy table a hub can sit among dark
    # patches that it allows, and merge with them into one shapeless region. The threshold
    # climbs instead: a hub, uniformly dark with a sharp edge, separates from the lighter
    # clutter around it at some level and keeps its shape there.
    candidates = []  # in order of threshold
    for level_thr in _thresholds(floor, float(off_cable.max())):
        dark = cv2.morphologyEx((off_cable > level_thr).astype(np.uint8), cv2.MORPH_OPEN, opening)
        candidates += _hub_shaped(dark, smooth, darkness, seg.mask, spread, cfg, w)
    found = []
    while candidates:
        best = max(candidates, key=lambda c: c[2])
        same = [_overlap(c[0], best[0]) for c in candidates]  # one hub at several thresholds
        # Its box: the fullest outline (the lowest threshold) nearly as rectangular as the best.
        found.append(
            next(
                c
                for c, s in zip(candidates, same, strict=True)
                if s and c[2] >= best[2] - _RECTANGULARITY_SLACK
            )
        )
        candidates = [c for c, s in zip(candidates, same, strict=True) if not s]
    # Stable order: left to right, then top to bottom.
    found.sort(key=lambda c: (float(c[0][:, 0].mean()), float(c[0][:, 1].mean())))
    hubs = [
        Hub(id=i, corners=seg.to_image(box), darkness=level)
        for i, (box, level, _) in enumerate(found)
    ]
    logger.debug("hubs: %d found", len(hubs))
    return hubs
