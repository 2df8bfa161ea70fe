"""Foreground objects lying on the cables, found in the image alone, and the cables they hide.

An object is a region that differs from the table, in colour or in brightness and of either
sign (soft-coloured boxes, white or grey ones), and is much wider than a cable. The stage works
on a copy of the image shrunk by a whole factor, in which cables are a few pixels wide:

1. the table's colour is a median over windows a quarter of the image wide (objects and cables
   are too small a share of such a window to move it);
2. a pixel differs from the table when its RGB distance from it exceeds a multiple of the bare
   table's typical distance (noise and texture, measured off the cables and hubs), and a floor;
3. an opening several cable widths across removes everything thin: cables, even two or three
   side by side, their crossings and their shadows; nothing near a hub is looked at (hubs are
   dark rectangles of their own stage, and their plugs sit just outside them);
4. a component that is left is an object when it is large enough, not most of the picture,
   mostly off the cable mask (not a knot of cables whose gaps blurred shut), not a dark
   rectangle (a hub the hub stage missed), and has a sharp edge: just outside it the table is
   back to its own colour. A blotch of a textured table fades out slowly and fails;
5. its outline is the convex hull of the region where the distance is at least half the
   object's own, less the cable-coloured pixels along its edge (cables that run along it or
   into it) and what a narrower opening finds thin there.

A dark object on a light table is, to this system, a hub: detect_hubs takes dark blobs of a
hub's size for hubs, and they are never objects.

:func:`mark_occlusions` then says which traces run under each object: a cable enters the
object (cable pixels in a thin ring just outside its outline) and the trace comes within a
cable width or two of it there, or ends at it.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np

from app.config import ObjectsConfig
from app.perception.segmentation import CableMask, table_background
from app.perception.types import Hub, Trace

logger = logging.getLogger(__name__)

# The ring in which the table must be back to its colour (the sharp-edge test), in cable
# widths outside the object's region: beyond its blurred edge, within a couple of widths.
_EDGE_RING_WIDTHS = (0.75, 2.5)
# An object's edge is where its distance from the table falls to this share of its median.
_EDGE_LEVEL_SHARE = 0.5
# Cables running over an object cut it into pieces; a piece smaller than this share of the
# object is a sliver between a cable and the object's edge, and is dropped.
_MIN_PART_SHARE = 0.1
# A cable-mask pixel is cable-coloured (not an object's dark edge) when it is closer to the
# cables' median colour than this share of the cables' contrast with the table.
_CABLE_COLOUR_SHARE = 0.4
# Cable-coloured pixels are dropped from an object only this close to its region's edge.
_CABLE_BAND_WIDTHS = 1.5
# At least this share of an object's region is off the cable mask.
_MIN_OFF_CABLE_SHARE = 0.5
# Cable pixels closer than this to an object's outline may be its own blurred edge or corners
# (which the cable mask can pick up); the occlusion ring starts here, in cable widths.
_OCCLUSION_RING_START_WIDTHS = 0.5
# A trace point is on the cable that enters the object when one of those ring pixels is this
# close to it, in cable widths.
_ON_ENTERING_CABLE_WIDTHS = 1.0


@dataclass(frozen=True)
class SceneObject:
    """A foreground object, in image pixels [x, y]."""

    id: int
    polygon: np.ndarray  # (N, 2) float, its outline (the convex hull of what is seen)
    centre_xy: tuple[float, float]
    short_axis: tuple[float, float]  # unit vector along its short side (min-area rectangle)
    short_side_px: float
    long_side_px: float
    area_px: float
    occludes: tuple[int, ...] = ()  # ids of the traces (their start connectors) it hides
    # A cable enters it (cable pixels just outside its outline), whether or not a trace got
    # there: it may hide a cable even when ``occludes`` is empty.
    hides_cable: bool = False

    @property
    def hides_any_cable(self) -> bool:
        """It hides part of a trace or a cable enters it."""
        return bool(self.occludes) or self.hides_cable


def _odd(n: float) -> int:
    k = max(3, round(n))
    return k if k % 2 == 1 else k + 1


def _disc(diameter: float) -> np.ndarray:
    k = _odd(diameter)
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))


def _cable_width(seg: CableMask, shape: tuple[int, int], cfg: ObjectsConfig) -> float:
    """The measured cable width, or a nominal one when the image holds no cable."""
    if not seg.is_empty:
        return seg.cable_width_px
    return cfg.fallback_width_long_side_share * max(shape)


def _hub_zone(hubs: Sequence[Hub], scale: float, margin: float, shape: tuple[int, int]):
    """Pixels of the small copy within ``margin`` (small pixels) of a hub's rectangle."""
    zone = np.zeros(shape, np.uint8)
    for hub in hubs:
        corners = (np.asarray(hub.corners, np.float64) + 0.5) * scale - 0.5
        (cx, cy), (rw, rh), angle = cv2.minAreaRect(corners.astype(np.float32))
        grown = cv2.boxPoints(((cx, cy), (rw + 2 * margin, rh + 2 * margin), angle))
        cv2.fillPoly(zone, [np.round(grown).astype(np.int32)], 1)
    return zone


def _hub_like(region: np.ndarray, lighter: np.ndarray, min_rectangularity: float) -> bool:
    """Is the region mostly darker than the table, that part rectangular, as a hub is? The hub
    stage can miss a hub (on a textured table, say); the robot must not try to pick it up."""
    dark = (region > 0) & (lighter < 0.0)
    # Most of it darker than the table (the rest may be the light plugs beside a hub).
    if np.count_nonzero(dark) < 0.5 * np.count_nonzero(region):
        return False
    ys, xs = np.nonzero(dark)
    (_, _), (rw, rh), _ = cv2.minAreaRect(np.stack([xs, ys], axis=1).astype(np.float32))
    return len(xs) >= min_rectangularity * (rw + 1.0) * (rh + 1.0)


def _to_image(xy: np.ndarray, scale: float) -> np.ndarray:
    return (np.asarray(xy, np.float64) + 0.5) / scale - 0.5


def _make_object(i: int, polygon: np.ndarray) -> SceneObject:
    """Centre, sides and short axis of an outline (image pixels)."""
    poly32 = polygon.astype(np.float32)
    m = cv2.moments(poly32)
    area = float(m["m00"])
    centre = (m["m10"] / area, m["m01"] / area) if area > 0 else tuple(polygon.mean(axis=0))
    rect = cv2.minAreaRect(poly32)
    c = cv2.boxPoints(rect).astype(np.float64)
    e1, e2 = c[1] - c[0], c[2] - c[1]
    l1, l2 = float(np.hypot(*e1)), float(np.hypot(*e2))
    short_vec, short, long_ = (e1, l1, l2) if l1 <= l2 else (e2, l2, l1)
    axis = short_vec / max(np.hypot(*short_vec), 1e-9)
    # One sign for the same axis, whatever corner OpenCV started from.
    if axis[0] < -1e-9 or (abs(axis[0]) <= 1e-9 and axis[1] < 0):
        axis = -axis
    return SceneObject(
        id=i,
        polygon=polygon,
        centre_xy=(float(centre[0]), float(centre[1])),
        short_axis=(float(axis[0]), float(axis[1])),
        short_side_px=short,
        long_side_px=long_,
        area_px=area,
    )


def detect_objects(
    rgb: np.ndarray, seg: CableMask, hubs: Sequence[Hub], cfg: ObjectsConfig
) -> tuple[SceneObject, ...]:
    """Foreground objects in an RGB uint8 image (see the module docstring), left to right."""
    if rgb.ndim == 2:
        rgb = np.repeat(rgb[:, :, None], 3, axis=2)
    h_img, w_img = rgb.shape[:2]
    width = _cable_width(seg, (h_img, w_img), cfg)
    if width <= 0:
        return ()
    # Down by a whole factor (fast and exact averaging); the few rows and columns beyond the
    # last whole block are left out.
    k = max(1, min(round(width / cfg.work_cable_width_px), min(h_img, w_img) // 32))
    scale = 1.0 / k
    w = width * scale  # cable width in pixels of the small copy
    size = (w_img // k, h_img // k)
    small = rgb[: size[1] * k, : size[0] * k, :3]
    if k > 1:
        small = cv2.resize(small, size, interpolation=cv2.INTER_AREA)
    small = small.astype(np.float32)
    sigma = cfg.smooth_sigma_widths * w
    if sigma >= 0.3:
        small = cv2.GaussianBlur(small, (0, 0), sigma)
    sq = np.zeros(small.shape[:2], np.float32)
    lighter = np.zeros(small.shape[:2], np.float32)  # brightness over the table's, summed RGB
    for c in range(3):
        d = small[..., c] - table_background(small[..., c], cfg.table_window_fraction)
        sq += d * d
        lighter += d
    dist = cv2.sqrt(sq)
    shape = dist.shape

    cable_px = np.zeros(shape, np.uint8)
    if not seg.is_empty:
        # The cable mask on the small copy's grid (pixel centres map to centres).
        m = seg.scale / scale
        to_small = np.array([[m, 0.0, 0.5 * m - 0.5], [0.0, m, 0.5 * m - 0.5]])
        cable_px = cv2.warpAffine(
            seg.mask, to_small, size, flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
        )
    # The cables and their surroundings (rim, shadow, blur), kept out of the table's statistics.
    cables = cv2.dilate(cable_px, _disc(2.0 * w))
    cable_edge = cv2.dilate(cable_px, _disc(w))  # with their blurred edges
    # The cables' own colour and contrast: the cable mask also holds the odd dark side face or
    # edge of an object, which is not cable-coloured.
    on_cable = cable_px[::2, ::2] > 0
    cable_rgb = np.median(small[::2, ::2][on_cable], axis=0) if on_cable.any() else None
    cable_contrast = float(np.median(dist[::2, ::2][on_cable])) if on_cable.any() else 0.0
    zone = _hub_zone(hubs, scale, cfg.hub_margin_widths * w, shape)
    bare = (cables == 0) & (zone == 0)
    # The bare table's typical distance, from every other pixel (plenty, and faster).
    sub, sub_bare = dist[::2, ::2], bare[::2, ::2]
    typical = float(np.median(sub[sub_bare])) if sub_bare.any() else float(np.median(sub))
    thr = max(cfg.min_difference_spread_ratio * typical, cfg.min_difference_levels)
    differs = ((dist > thr) & (zone == 0)).astype(np.uint8)
    wide = cv2.morphologyEx(differs, cv2.MORPH_OPEN, _disc(cfg.opening_widths * w))

    n, labels, stats, _ = cv2.connectedComponentsWithStats(wide, connectivity=8)
    small_disc = _disc(0.5 * cfg.opening_widths * w)
    min_area = cfg.min_area_widths2 * w * w
    max_area = cfg.max_area_fraction * shape[0] * shape[1]
    r_in, r_out = (_EDGE_RING_WIDTHS[0] * w, _EDGE_RING_WIDTHS[1] * w)
    pad = int(np.ceil(r_out)) + 2
    found: list[np.ndarray] = []
    for i in range(1, n):
        area = float(stats[i, cv2.CC_STAT_AREA])
        x, y, bw, bh = (int(v) for v in stats[i, :4])
        if area < min_area or area > max_area:
            logger.debug("objects: region at (%d, %d) too small or too large (%d)", x, y, area)
            continue
        x0, y0 = max(0, x - pad), max(0, y - pad)
        x1, y1 = min(shape[1], x + bw + pad), min(shape[0], y + bh + pad)
        region = (labels[y0:y1, x0:x1] == i).astype(np.uint8)
        level = float(np.median(dist[y0:y1, x0:x1][region > 0]))
        if _hub_like(region, lighter[y0:y1, x0:x1], cfg.hub_like_min_rectangularity):
            logger.debug("objects: region at (%d, %d) is a dark rectangle: a hub", x, y)
            continue
        ring = cv2.dilate(region, _disc(2 * r_out)) & ~cv2.dilate(region, _disc(2 * r_in))
        # Off the cables, hubs and other objects (whatever the table's colour is there).
        ring = (ring > 0) & bare[y0:y1, x0:x1] & (wide[y0:y1, x0:x1] == 0)
        edge = float(np.median(dist[y0:y1, x0:x1][ring])) / max(level, 1e-6) if ring.any() else 0.0
        if edge > cfg.max_edge_share:
            logger.debug("objects: region at (%d, %d) fades out (%.2f): a table blotch", x, y, edge)
            continue
        logger.debug("objects: region at (%d, %d) has a sharp edge (%.2f)", x, y, edge)
        # The object's edge is where the distance falls to half the object's own (blur and
        # smoothing spread the low, noise-level threshold beyond it).
        # Cables that run along its edge or over it are no part of its outline: the pieces
        # of the object they leave are (those that are not mere slivers).
        core = (region > 0) & (dist[y0:y1, x0:x1] > _EDGE_LEVEL_SHARE * level)
        if cable_rgb is not None:
            off = small[y0:y1, x0:x1] - cable_rgb
            cable_like = (cable_px[y0:y1, x0:x1] > 0) & (
                np.sqrt((off * off).sum(axis=2)) < _CABLE_COLOUR_SHARE * cable_contrast
            )
            # With their blurred edges; only in a band along the region's edge (deeper in, a
            # dark object on a light table may look like cable, and a cable over the object
            # changes nothing).
            cable_like = cv2.dilate(cable_like.astype(np.uint8), _disc(w))
            inner = cv2.erode(region, _disc(2 * _CABLE_BAND_WIDTHS * w))
            core &= (cable_like == 0) | (inner > 0)
        # What is left of cables deeper in (the middle of a bundle that ran into the object)
        # is thin: a second, narrower opening removes it.
        core = cv2.morphologyEx(core.astype(np.uint8), cv2.MORPH_OPEN, small_disc)
        m, parts, part_stats, _ = cv2.connectedComponentsWithStats(core, connectivity=8)
        if m <= 1:
            continue
        part_area = part_stats[1:, cv2.CC_STAT_AREA]
        keep = np.concatenate([[0], part_area >= _MIN_PART_SHARE * part_area.sum()])
        core = keep[parts].astype(np.uint8)
        # Mostly cable: several cables abreast or crossing, the gaps between them blurred shut.
        off_cable = int(np.count_nonzero((region > 0) & (cable_edge[y0:y1, x0:x1] == 0)))
        if off_cable < min_area or off_cable < _MIN_OFF_CABLE_SHARE * area:
            logger.debug(
                "objects: region at (%d, %d) is mostly cable (%d of %d)", x, y, off_cable, area
            )
            continue
        if np.count_nonzero(core) < min_area:
            continue
        contours, _ = cv2.findContours(core, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        pts = np.concatenate([c.reshape(-1, 2) for c in contours]).astype(np.float64)
        # The outline of the pixels themselves (their corners), not of their centres.
        corners = np.concatenate(
            [pts + d for d in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5))]
        )
        hull = cv2.convexHull((corners + (x0, y0)).astype(np.float32)).reshape(-1, 2)
        found.append(_to_image(hull, scale))
    found.sort(key=lambda p: (float(p[:, 0].mean()), float(p[:, 1].mean())))
    objects = tuple(_make_object(i, p) for i, p in enumerate(found))
    logger.debug("objects: %d found (threshold %.1f grey levels)", len(objects), thr)
    return objects


def mark_occlusions(
    objects: Sequence[SceneObject], traces: Sequence[Trace], seg: CableMask, cfg: ObjectsConfig
) -> tuple[SceneObject, ...]:
    """``objects`` with ``occludes`` filled: the traces whose cable runs under each one."""
    if seg.is_empty:
        return tuple(replace(o, occludes=(), hides_cable=False) for o in objects)
    w = seg.width_work
    h_m, w_m = seg.mask.shape
    ring_lo = _OCCLUSION_RING_START_WIDTHS * w
    ring_hi = max(cfg.occlusion_ring_widths * w, ring_lo + 1.0)
    near = cfg.occlusion_near_widths * w
    paths = [seg.to_work(t.path) for t in traces]
    out = []
    for obj in objects:
        poly = seg.to_work(obj.polygon)
        pad = int(np.ceil(max(ring_hi, near) + 2 * w)) + 2
        x0, y0 = np.maximum(np.floor(poly.min(axis=0)).astype(int) - pad, 0)
        x1, y1 = np.minimum(np.ceil(poly.max(axis=0)).astype(int) + pad + 1, (w_m, h_m))
        if x1 <= x0 or y1 <= y0:
            out.append(replace(obj, occludes=()))
            continue
        inside = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillPoly(inside, [np.round(poly - (x0, y0)).astype(np.int32)], 1)
        # Distance to the object (0 inside it).
        to_obj = cv2.distanceTransform(1 - inside, cv2.DIST_L2, 5)
        ring = (to_obj > ring_lo) & (to_obj <= ring_hi) & (seg.mask[y0:y1, x0:x1] > 0)
        if not ring.any():
            out.append(replace(obj, occludes=(), hides_cable=False))
            continue
        to_ring = cv2.distanceTransform((~ring).astype(np.uint8), cv2.DIST_L2, 5)
        hidden = []
        for trace, path in zip(traces, paths, strict=True):
            if len(path) == 0:
                continue
            ij = np.round(path).astype(int) - (x0, y0)
            ok = (ij[:, 0] >= 0) & (ij[:, 1] >= 0) & (ij[:, 0] < x1 - x0) & (ij[:, 1] < y1 - y0)
            if not ok.any():
                continue
            cx, cy = ij[ok, 0], ij[ok, 1]
            close = to_obj[cy, cx] <= near
            on_cable = to_ring[cy, cx] <= _ON_ENTERING_CABLE_WIDTHS * w
            if np.any(close & on_cable):
                hidden.append(trace.start_connector)
        out.append(replace(obj, occludes=tuple(sorted(set(hidden))), hides_cable=True))
    return tuple(out)
