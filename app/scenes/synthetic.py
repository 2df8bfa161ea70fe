"""Fast synthetic test scenes: monochrome cables between hubs, drawn with OpenCV.

This is a picture generator with exact ground truth, not a physics simulator. A scene holds:

* a table: a flat grey level, optional texture, uneven light, vignette;
* dark hubs (8 x 5 cm, long side vertical) on the left and right edges of the workspace, with a
  light-grey plug at every connector on the hub's inner edge;
* cables, each from a connector on a left hub to one on a right hub, about 1.8 m long (scaled
  by ``px_per_cm``). A cable leaves its plug straight, then visits random oriented waypoints
  joined by turn-straight-turn paths (Dubins paths with bowed straights) whose turns have a
  radius of at least 5 cable widths; the control polygon so made is smoothed by a cubic
  B-spline (written here in numpy), so bends stay above ~2.5 cable widths of radius;
* deliberate tangential overlaps: stretches where a cable runs over or alongside an earlier
  one at a shallow angle (< 15 degrees) for several cable widths.

That is ``curve_style="smooth"``. With ``curve_style="wild"`` the cables are like those of
real scenes: the waypoint paths may turn tighter (radius >= 3 widths) and several
waypoints of every cable become tight shapes whose curvature ramps smoothly up to a peak of
1 / (0.67-1.5 cable widths): hairpins (the cable doubles back), teardrop loops (crossing
themselves at the neck), sharp S-bends; a plug's lead may curl straight back over the hub edge
region, and a hairpin or teardrop tip may touch or poke through an earlier cable. The pieces
are exact (G1) curves, resampled and smoothed by a cubic B-spline into a C2 centreline that
never bends tighter than 0.6 widths, so the drawn tube does not fold into a blob.

The number of crossings is steered towards ``SceneSpec.crossings_target``: every cable is
drawn several times at random and the candidate whose running crossing count is closest to
that cable's share of the target (and that makes no accidental shallow crossing) is kept.

The picture: antialiased thick polylines with tube shading (brighter centre), a thin dark rim
around every cable (so the top one stands out where cables cross, later cables on top), a
soft cast shadow, then uneven light, vignette, table texture, optical blur and sensor noise.

Sizes scale with ``cable_width_px`` (cable-sized things) or ``px_per_cm`` (scene-sized
things); ``px_per_cm`` is the image width over the 85 cm wide workspace (~5,500 cm^2), about
22.6 px/cm at 1920 px wide. Ground truth follows CONTRACTS.md §2, plus ``crossing_points``
(every crossing with its angle and whether it is tangential) and ``tangential_made`` (how many
overlaps were made on purpose).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np
from scipy.spatial import cKDTree
from scipy.special import ndtri

from app.errors import TraceError
from app.scenes.backdrops import BACKDROPS, Backdrop, cluttered_backdrop

logger = logging.getLogger(__name__)

WORKSPACE_WIDTH_CM = 85.0
"""Width of the workspace seen by the camera; ``px_per_cm = image width / this``."""
CABLE_LENGTH_CM = 180.0
"""Nominal cable length (a standard 1.8 m USB-C cable)."""
CABLE_LENGTH_RANGE = (0.62, 1.02)
"""Drawn (projected) cable length as a fraction of the nominal length."""
HUB_ACROSS_CM = 5.0
HUB_ALONG_CM = 8.0
PLUG_LENGTH_CM = 1.5
PLUG_WIDTH_CM = 0.9
CABLE_WIDTH_PER_IMAGE_WIDTH = 9.0 / 1920.0
"""Cable width relative to the image width (9 px at 1920 px wide, a 4 mm cable)."""
PATH_STEP_PX = 1.9
"""Ground-truth paths are resampled at this arc-length step (<= 2 px even after rounding)."""
MIN_BEND_RADIUS_WIDTHS = 2.5
"""Smallest bend radius a generated cable may have, in cable widths."""
MIN_TURN_RADIUS_WIDTHS = 5.0
"""Smallest radius of the turns in a cable's control path, in cable widths."""
POLARITIES = ("light_on_dark", "dark_on_light")
CURVE_STYLES = ("smooth", "wild")
WILD_MIN_BEND_RADIUS_WIDTHS = 0.6
"""Smallest bend radius of a ``"wild"`` cable, in cable widths (its hairpin tips)."""
WILD_TURN_RADIUS_WIDTHS = 3.0
"""Smallest radius of the ordinary (gentle) turns of a ``"wild"`` cable, in cable widths."""

# (n_cables, crossings_target, tangential_target) per tier, from METHOD.md.
_TIER_TABLE: tuple[tuple[int, int, int], ...] = ((2, 12, 2), (2, 15, 3), (3, 30, 3), (4, 40, 4))
_SHIFT = 4  # sub-pixel bits for cv2 drawing
_TWO_PI = 2.0 * math.pi

Box = tuple[float, float, float, float]
Pose = tuple[np.ndarray, float]


class SceneError(TraceError, ValueError):
    """A scene specification or a hand-made scene cannot be rendered as asked."""


@dataclass(frozen=True)
class SceneSpec:
    """What to render. Pixel sizes are in the image's pixels; grey levels in 0..255."""

    width: int = 1920
    height: int = 1080
    n_cables: int = 2
    cable_width_px: float = 9.0
    crossings_target: int = 12
    """Approximate number of crossings wanted (cable-cable and self)."""
    tangential_target: int = 2
    """Number of shallow-angle overlaps to make on purpose (needs >= 2 cables)."""
    polarity: str = "light_on_dark"
    """``"light_on_dark"`` (white cables, dark table) or ``"dark_on_light"``."""
    noise_sigma: float = 2.0
    """Gaussian sensor noise, grey levels."""
    blur_sigma: float = 0.6
    """Optical blur, px."""
    lighting_gradient: float = 0.15
    """Relative brightness change across the image (uneven light)."""
    vignette: float = 0.0
    """Relative darkening in the image corners."""
    texture_strength: float = 0.0
    """Table texture amplitude, grey levels (low-frequency blotches plus fine grain)."""
    shadow: bool = True
    """Soft cast shadow of cables and hubs on the table."""
    n_hubs: int = 2
    """Hubs on the left and right workspace edges, half on each side (even; 0 = no hubs)."""
    table_level: int | None = None
    """Table grey level; None = drawn at random for the polarity."""
    cable_level: int | None = None
    """Cable grey level; None = drawn at random for the polarity."""
    tier: int = 0
    """Benchmark tier this spec stands for (0 = none); copied into the ground truth."""
    curve_style: str = "smooth"
    """``"smooth"``: calm cables, bends of >= 2.5 widths radius. ``"wild"``: also hairpins,
    teardrop loops, sharp S-bends and curls at the plugs, bends down to 0.6 widths radius."""
    rim_strength: float = 1.0
    """Scales the thin dark rim drawn along each cable's edges (0 = none: where cables cross,
    nothing in the picture shows which one lies on top but the shading)."""
    shading: float = 1.0
    """Scales the tube shading, the cable's brighter centre (0 = flat cables)."""
    backdrop: str = "plain"
    """``"plain"``: the table is one grey level (plus ``texture_strength``). ``"cluttered"``:
    wood grain, printed patterns, paper, coloured patches, thin lines, blobs and shadows
    (:mod:`app.scenes.backdrops`), drawn from their own generator so that the cables are those
    of the plain scene with the same seed."""

    def __post_init__(self) -> None:
        """Reject values that cannot be rendered, with a message that says which."""
        if self.width < 64 or self.height < 64:
            raise SceneError(f"image must be at least 64x64 px, got {self.width}x{self.height}")
        if self.n_cables < 1:
            raise SceneError(f"n_cables must be >= 1, got {self.n_cables}")
        if not 1.0 <= self.cable_width_px <= 0.05 * min(self.width, self.height):
            raise SceneError(
                f"cable_width_px={self.cable_width_px} must lie in [1, 5% of the image size]"
            )
        if self.crossings_target < 0 or self.tangential_target < 0:
            raise SceneError("crossings_target and tangential_target must be >= 0")
        if self.polarity not in POLARITIES:
            raise SceneError(f"polarity must be one of {POLARITIES}, got {self.polarity!r}")
        if self.curve_style not in CURVE_STYLES:
            raise SceneError(f"curve_style must be one of {CURVE_STYLES}, got {self.curve_style!r}")
        if self.backdrop not in BACKDROPS:
            raise SceneError(f"backdrop must be one of {BACKDROPS}, got {self.backdrop!r}")
        if self.n_hubs < 0 or self.n_hubs % 2:
            raise SceneError(f"n_hubs must be an even number >= 0, got {self.n_hubs}")
        for name in ("rim_strength", "shading"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise SceneError(f"{name} must be in 0..1, got {getattr(self, name)}")
        for name in ("noise_sigma", "blur_sigma", "lighting_gradient", "vignette"):
            if getattr(self, name) < 0:
                raise SceneError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.lighting_gradient > 1.0 or self.vignette > 1.0:
            raise SceneError("lighting_gradient and vignette are fractions and must be <= 1")
        for name in ("table_level", "cable_level"):
            level = getattr(self, name)
            if level is not None and not 0 <= level <= 255:
                raise SceneError(f"{name} must be in 0..255, got {level}")

    @property
    def px_per_cm(self) -> float:
        """Image scale: the 85 cm workspace width spans the image width."""
        return self.width / WORKSPACE_WIDTH_CM


def tier_spec(tier: int, width: int = 1920, height: int = 1080, **overrides: Any) -> SceneSpec:
    """The scene spec of a benchmark tier (1-4, METHOD.md) at the given image size.

    Tiers: cables 2/2/3/4, crossings about 12/15/30/40, tangential overlaps made 2/3/3/4 (the
    measured tangential count also holds the few shallow crossings that happen by chance).
    The cable width scales with the image width (9 px at 1920). Any SceneSpec field can be
    overridden by keyword.
    """
    if tier not in range(1, len(_TIER_TABLE) + 1):
        raise SceneError(f"tier must be 1..{len(_TIER_TABLE)}, got {tier}")
    n_cables, crossings, tangential = _TIER_TABLE[tier - 1]
    spec = SceneSpec(
        width=width,
        height=height,
        n_cables=n_cables,
        cable_width_px=round(CABLE_WIDTH_PER_IMAGE_WIDTH * width, 2),
        crossings_target=crossings,
        tangential_target=tangential,
        tier=tier,
    )
    try:
        return replace(spec, **overrides)
    except TypeError as exc:
        raise SceneError(f"unknown SceneSpec field in overrides: {exc}") from exc


@dataclass(frozen=True)
class RenderedScene:
    """A rendered picture and its ground truth (CONTRACTS.md §2)."""

    image: np.ndarray
    """H x W x 3 uint8, RGB order."""
    ground_truth: dict
    """JSON-serialisable scene ground truth."""


# ---------------------------------------------------------------------------------------------
# Polylines, splines, intersections
# ---------------------------------------------------------------------------------------------


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z component of the 2-D cross product, row-wise."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _drop_repeats(poly: np.ndarray) -> np.ndarray:
    """The polyline without zero-length segments."""
    if len(poly) < 2:
        return poly
    keep = np.ones(len(poly), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(poly, axis=0)) > 1e-9, axis=1)
    return poly[keep]


def _arc_length(poly: np.ndarray) -> np.ndarray:
    """Cumulative arc length at every vertex (starts at 0)."""
    if len(poly) < 2:
        return np.zeros(len(poly))
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))])


def _resample(poly: np.ndarray, step: float) -> np.ndarray:
    """Points every <= ``step`` of arc length along a polyline, first and last kept exactly."""
    poly = _drop_repeats(poly)
    s = _arc_length(poly)
    if len(poly) < 2:
        return poly.copy()
    n = max(1, math.ceil(s[-1] / step))
    si = np.linspace(0.0, s[-1], n + 1)
    out = np.column_stack([np.interp(si, s, poly[:, 0]), np.interp(si, s, poly[:, 1])])
    out[0], out[-1] = poly[0], poly[-1]
    return out


def _bspline(ctrl: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample a uniform cubic B-spline about every ``spacing`` px.

    ``ctrl`` should have its end points repeated three times so that the curve starts and ends
    on them. Returns (points, curvature in 1/px; 0 where the speed vanishes).
    """
    q = np.asarray(ctrl, dtype=float)
    nseg = len(q) - 3
    leg = np.hypot(*np.diff(q, axis=0).T)
    seg_len = np.maximum(np.maximum(leg[:-2], leg[1:-1]), leg[2:])
    counts = np.maximum(2, np.ceil(seg_len / spacing).astype(int))
    seg = np.repeat(np.arange(nseg), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    t = (np.arange(len(seg)) - first) / np.repeat(counts, counts)
    seg = np.append(seg, nseg - 1)
    t = np.append(t, 1.0)[:, None]
    t2, t3, u = t * t, t * t * t, 1.0 - t
    basis = (u**3 / 6, (3 * t3 - 6 * t2 + 4) / 6, (-3 * t3 + 3 * t2 + 3 * t + 1) / 6, t3 / 6)
    d_basis = (-(u**2) / 2, (3 * t2 - 4 * t) / 2, (-3 * t2 + 2 * t + 1) / 2, t2 / 2)
    dd_basis = (u, 3 * t - 2, 1 - 3 * t, t)
    rows = [q[seg + k] for k in range(4)]
    pts = sum(basis[k] * rows[k] for k in range(4))
    d1 = sum(d_basis[k] * rows[k] for k in range(4))
    d2 = sum(dd_basis[k] * rows[k] for k in range(4))
    speed = np.hypot(d1[:, 0], d1[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        curv = np.abs(_cross(d1, d2)) / speed**3
    curv[~np.isfinite(curv) | (speed < 1e-6 * max(1.0, float(speed.max())))] = 0.0
    return pts, curv


def _fold_angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Angle between two lines (not directions) in degrees, in [0, 90]."""
    nu = np.hypot(u[..., 0], u[..., 1])
    nv = np.hypot(v[..., 0], v[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.abs(np.sum(u * v, axis=-1)) / (nu * nv)
    return np.degrees(np.arccos(np.clip(np.nan_to_num(c, nan=1.0), 0.0, 1.0)))


_CHUNK = 16


class _Poly:
    """A polyline with what intersection and proximity tests need, computed once."""

    def __init__(self, pts: np.ndarray, near_step: float | None = None) -> None:
        self.pts = _drop_repeats(np.asarray(pts, dtype=float))
        self.p0 = self.pts[:-1]
        self.v = np.diff(self.pts, axis=0)
        self.arc = _arc_length(self.pts)
        n = len(self.p0)
        if n:
            starts = np.arange(0, n, _CHUNK)
            self.lo = np.minimum.reduceat(np.minimum(self.p0, self.pts[1:]), starts, axis=0)
            self.hi = np.maximum.reduceat(np.maximum(self.p0, self.pts[1:]), starts, axis=0)
        else:
            self.lo = self.hi = np.zeros((0, 2))
        # Evenly spaced points for proximity tests (the polyline itself when near_step is None).
        self.near = self.pts if near_step is None else _resample(self.pts, near_step)
        self.near_arc = _arc_length(self.near)
        self._tree: cKDTree | None = None

    @property
    def tree(self) -> cKDTree:
        """KD-tree of the proximity points, built on first use."""
        if self._tree is None:
            self._tree = cKDTree(self.near)
        return self._tree

    def arc_at(self, seg: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Arc length at parameter t of segment seg."""
        return self.arc[seg] + t * (self.arc[seg + 1] - self.arc[seg])


@dataclass(frozen=True)
class _Hits:
    """Segment-segment intersections between two polylines."""

    sa: np.ndarray
    """Arc length along the first polyline."""
    xy: np.ndarray
    angle: np.ndarray
    """Crossing angle, degrees in [0, 90]."""


def _intersections(a: _Poly, b: _Poly | None, self_gap: int = 0) -> _Hits:
    """All proper intersections of ``a`` with ``b`` (or with itself when b is None).

    Only chunk pairs whose bounding boxes overlap are tested. Segments are half-open
    ([start, end)), so a crossing through a vertex counts once; in a self test, neighbouring
    segments are skipped, and so are chunks fewer than ``self_gap`` chunks apart (for curves
    whose bend radius rules out such tight loops).
    """
    same = b is None
    b = a if b is None else b
    na, nb = len(a.p0), len(b.p0)
    if na == 0 or nb == 0:
        return _Hits(np.zeros(0), np.zeros((0, 2)), np.zeros(0))
    ov = np.all(a.lo[:, None, :] <= b.hi[None, :, :], axis=2)
    ov &= np.all(b.lo[None, :, :] <= a.hi[:, None, :], axis=2)
    if same:
        ov = np.triu(ov, k=self_gap)
    ca, cb = np.nonzero(ov)
    off = np.arange(_CHUNK)
    shape = (len(ca), _CHUNK, _CHUNK)  # every segment of chunk ca against every one of cb
    ia = np.broadcast_to(ca[:, None, None] * _CHUNK + off[None, :, None], shape).ravel()
    ib = np.broadcast_to(cb[:, None, None] * _CHUNK + off[None, None, :], shape).ravel()
    valid = (ia < na) & (ib < nb)
    if same:
        valid &= ib > ia + 1
    ia, ib = ia[valid], ib[valid]
    r, s = a.v[ia], b.v[ib]
    qp = b.p0[ib] - a.p0[ia]
    den = _cross(r, s)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _cross(qp, s) / den
        u = _cross(qp, r) / den
    hit = (den != 0) & (t >= 0) & (t < 1) & (u >= 0) & (u < 1)
    ia, ib, t = ia[hit], ib[hit], t[hit]
    xy = a.p0[ia] + t[:, None] * a.v[ia]
    return _Hits(a.arc_at(ia, t), xy, _fold_angle(a.v[ia], b.v[ib]))


def _close_mask(a: _Poly, b: _Poly | None, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Which proximity points of ``a`` lie within ``width`` of ``b`` (of another part of ``a``
    when b is None, more than 3 widths away along the cable), and the nearest such point."""
    close = np.zeros(len(a.near), dtype=bool)
    partner = np.zeros(len(a.near), dtype=int)
    if b is None:
        pairs = a.tree.query_pairs(width, output_type="ndarray")
        if len(pairs):
            pairs = pairs[np.abs(a.near_arc[pairs[:, 1]] - a.near_arc[pairs[:, 0]]) > 3 * width]
            lo, hi = pairs.min(axis=1), pairs.max(axis=1)
            close[lo] = True
            partner[lo] = hi
    else:
        dist, idx = b.tree.query(a.near, distance_upper_bound=width)
        close = dist <= width
        partner = np.where(close, idx, 0)
    return close, partner


def _runs(mask: np.ndarray, arc: np.ndarray, join: float) -> list[tuple[int, int]]:
    """Inclusive (start, end) index pairs of the True runs, runs less than ``join`` apart (in
    arc length) merged."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    runs: list[tuple[int, int]] = []
    for r0, r1 in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True):
        if runs and arc[r0] - arc[runs[-1][1]] <= join:
            runs[-1] = (runs[-1][0], int(r1))
        else:
            runs.append((int(r0), int(r1)))
    return runs


def _pair_events(
    a: _Poly,
    b: _Poly | None,
    ids: tuple[int, int],
    width: float,
    tangential_deg: float,
    self_gap: int = 0,
) -> list[dict]:
    """Crossing events between cables a and b (b None: a with itself)."""
    hits = _intersections(a, b, self_gap)
    close, partner = _close_mask(a, b, width)
    other = a if b is None else b
    long_run = 2.0 * width / math.sin(math.radians(min(max(tangential_deg, 1e-3), 90.0)))
    step = float(np.max(np.diff(a.near_arc))) if len(a.near) > 1 else 0.0
    used = np.zeros(len(hits.sa), dtype=bool)
    events = []
    for r0, r1 in _runs(close, a.near_arc, max(width, 2.5 * step)):
        s0, s1 = a.near_arc[r0], a.near_arc[r1]
        # How long the two stay close: the shorter of the stretches on either cable.
        on_b = other.near_arc[partner[r0 : r1 + 1][close[r0 : r1 + 1]]]
        length = min(s1 - s0, float(on_b.max() - on_b.min()))
        inside = np.flatnonzero((hits.sa >= s0 - step) & (hits.sa <= s1 + step) & ~used)
        if len(inside):
            used[inside] = True
            k = inside[np.argmin(hits.angle[inside])]
            angle = float(hits.angle[k])
            tangential = angle < tangential_deg or length >= long_run
            events.append(_event(hits.xy[k], angle, ids, tangential, hits.sa[k]))
        elif length >= 4.0 * width:
            mid = (r0 + r1) // 2
            xy = 0.5 * (a.near[mid] + other.near[partner[mid]])
            along_b = other.near[partner[r1]] - other.near[partner[r0]]
            angle = float(_fold_angle(a.near[r1] - a.near[r0], along_b))
            events.append(_event(xy, angle, ids, True, a.near_arc[mid]))
    for k in np.flatnonzero(~used):  # only numerically stray hits end up here
        angle = float(hits.angle[k])
        events.append(_event(hits.xy[k], angle, ids, angle < tangential_deg, hits.sa[k]))
    return events


def _event(
    xy: np.ndarray, angle: float, ids: tuple[int, int], tangential: bool, order: float
) -> dict:
    """One crossing record (``_order`` is removed before it is returned)."""
    return {
        "xy": [round(float(xy[0]), 2), round(float(xy[1]), 2)],
        "angle_deg": round(angle, 1),
        "cables": [int(ids[0]), int(ids[1])],
        "tangential": bool(tangential),
        "_order": float(order),
    }


def count_crossings(
    paths: list[np.ndarray], tangential_deg: float = 20.0, cable_width_px: float = 9.0
) -> tuple[int, int, list[dict]]:
    """Count the crossings of cable centrelines, cable-cable and self.

    A crossing is an intersection of two centreline segments. Intersections of the same two
    cables on one stretch where they stay within one ``cable_width_px`` of each other make one
    crossing (with the smallest angle there). A crossing is tangential when its angle is below
    ``tangential_deg``, or when the cables stay that close for as long as a crossing at
    ``tangential_deg`` would keep them. Two cables side by side (within one width for at least
    4 widths) without intersecting are a tangential crossing too.

    Returns (crossings, tangential crossings, records); each record is
    ``{"xy": [x, y], "angle_deg": a, "cables": [i, j], "tangential": bool}`` with i <= j,
    sorted by cable pair and position along cable i.
    """
    if cable_width_px <= 0:
        raise SceneError(f"cable_width_px must be > 0, got {cable_width_px}")
    polys = []
    for k, p in enumerate(paths):
        arr = np.asarray(p, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
            raise SceneError(f"path {k} must be a finite (N, 2) array of [x, y] points")
        polys.append(_Poly(arr, near_step=min(2.0, cable_width_px / 4.0)))
    events: list[dict] = []
    for i, a in enumerate(polys):
        for j in range(i, len(polys)):
            if len(a.p0) and len(polys[j].p0):
                b = None if i == j else polys[j]
                events += _pair_events(a, b, (i, j), cable_width_px, tangential_deg)
    events.sort(key=lambda e: (e["cables"][0], e["cables"][1], e["_order"]))
    for e in events:
        del e["_order"]
    return len(events), sum(e["tangential"] for e in events), events


# ---------------------------------------------------------------------------------------------
# Scene layout
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Layout:
    """Where hubs, connectors and cables go, in pixels."""

    hubs: list[tuple[int, int, int, int]]
    starts: np.ndarray
    """(n, 2) connector 0 of every cable, on a left hub's inner edge."""
    ends: np.ndarray
    """(n, 2) connector 1 of every cable, on a right hub's inner edge."""
    inner: Box
    """Where a cable may run once it has left its plug (clear of hubs, plugs, image border)."""
    region: Box
    """Where random waypoints are drawn."""
    plug_length: float
    plug_width: float


def _plug_size(spec: SceneSpec) -> tuple[float, float]:
    """(length, width) of a plug in px."""
    ppcm = spec.px_per_cm
    return PLUG_LENGTH_CM * ppcm, max(PLUG_WIDTH_CM * ppcm, 1.6 * spec.cable_width_px)


def _layout(spec: SceneSpec, rng: np.random.Generator) -> _Layout:
    """Place hubs and connectors."""
    w_img, h_img, w = spec.width, spec.height, spec.cable_width_px
    hub_w, hub_h = HUB_ACROSS_CM * spec.px_per_cm, HUB_ALONG_CM * spec.px_per_cm
    plug_len, plug_w = _plug_size(spec)
    per_side = max(1, spec.n_hubs // 2)
    if per_side * hub_h * 1.15 > h_img:
        raise SceneError(f"{spec.n_hubs} hubs of {hub_h:.0f} px do not fit in {h_img} px height")
    band = h_img / per_side
    sides: list[list[tuple[int, int, int, int]]] = []
    for side in (0, 1):
        margin_x = rng.uniform(0.015, 0.03) * w_img
        boxes = []
        for k in range(per_side):
            cy = band * (k + 0.5) + rng.uniform(-0.08, 0.08) * min(band, 0.5 * h_img)
            cy = float(np.clip(cy, hub_h / 2 + 0.02 * h_img, h_img - hub_h / 2 - 0.02 * h_img))
            x0 = margin_x if side == 0 else w_img - 1 - margin_x - hub_w
            boxes.append(
                (round(x0), round(cy - hub_h / 2), round(x0 + hub_w), round(cy + hub_h / 2))
            )
        sides.append(boxes)

    n = spec.n_cables
    ends = np.zeros((2, n, 2))
    hub_of = np.arange(n) % per_side
    for side, boxes in enumerate(sides):
        perm = rng.permutation(n)  # which cable takes which slot
        slot = 0
        for k, (x0, y0, x1, y1) in enumerate(boxes):
            members = perm[slot : slot + int(np.sum(hub_of == k))]
            slot += len(members)
            usable = (y1 - y0) - 2.0 * plug_w
            gap = rng.uniform(3.6, 4.6) * w
            if len(members) > 1 and gap * (len(members) - 1) > usable:
                gap = usable / (len(members) - 1)
                if gap <= 3.0 * w:
                    raise SceneError(
                        f"{len(members)} connectors do not fit on a {y1 - y0} px hub more than "
                        "3 cable widths apart; use more hubs or thinner cables"
                    )
            span = gap * (len(members) - 1)
            cy = 0.5 * (y0 + y1) + rng.uniform(-0.5, 0.5) * max(0.0, usable - span)
            x = x1 + 1.0 if side == 0 else x0 - 1.0
            for r, cable in enumerate(members):
                ends[side, cable] = (x, cy - span / 2 + r * gap)
    clear = 0.8 * plug_len + 1.5 * w
    margin_y = max(3.0 * w, 0.025 * h_img)
    inner = (
        max(b[2] for b in sides[0]) + clear,
        margin_y,
        min(b[0] for b in sides[1]) - clear,
        h_img - 1 - margin_y,
    )
    pad = 4.0 * w
    region = (inner[0] + pad, inner[1] + pad, inner[2] - pad, inner[3] - pad)
    if region[2] - region[0] < 30 * w or region[3] - region[1] < 30 * w:
        raise SceneError(
            f"a {w_img}x{h_img} image leaves too little room for {w:.1f} px cables between hubs"
        )
    hubs = [b for boxes in sides for b in boxes] if spec.n_hubs else []
    return _Layout(hubs, ends[0], ends[1], inner, region, plug_len, plug_w)


# ---------------------------------------------------------------------------------------------
# Cable curves
# ---------------------------------------------------------------------------------------------


def _inside(pts: np.ndarray, box: Box) -> bool:
    """Whether every point lies in the box."""
    x0, y0, x1, y1 = box
    x, y = pts[:, 0], pts[:, 1]
    return bool(np.all((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)))


@dataclass(frozen=True)
class _Dubins:
    """A turn-straight-turn path: arc (centre c0, radius r0, sense s0, sweep a0 from heading
    h0), straight at heading phi from q0 to q1, arc (c1, r1, s1, sweep a1)."""

    length: float
    h0: float
    c0: tuple[float, float]
    r0: float
    s0: float
    a0: float
    phi: float
    q0: tuple[float, float]
    q1: tuple[float, float]
    straight: float
    c1: tuple[float, float]
    r1: float
    s1: float
    a1: float


def _dubins_options(
    pose0: Pose, pose1: Pose, r0: float, r1: float, max_sweep: float
) -> list[_Dubins]:
    """The turn-straight-turn paths from pose0 to pose1 (s = +1 turns towards +y x +x).

    A point moving with heading h on an arc of sense s about centre c is at
    ``c + s r (sin h, -cos h)``.
    """
    (x0, y0), h0 = pose0
    (x1, y1), h1 = pose1
    out = []
    for s0 in (1.0, -1.0):
        c0 = (x0 - s0 * r0 * math.sin(h0), y0 + s0 * r0 * math.cos(h0))
        for s1 in (1.0, -1.0):
            c1 = (x1 - s1 * r1 * math.sin(h1), y1 + s1 * r1 * math.cos(h1))
            dx, dy = c1[0] - c0[0], c1[1] - c0[1]
            dist = math.hypot(dx, dy)
            k = s0 * r0 - s1 * r1
            if dist < 1e-9 or abs(k) > dist:
                continue
            phi = math.atan2(dy, dx) + math.asin(k / dist)
            sp, cp = math.sin(phi), math.cos(phi)
            q0 = (c0[0] + s0 * r0 * sp, c0[1] - s0 * r0 * cp)
            q1 = (c1[0] + s1 * r1 * sp, c1[1] - s1 * r1 * cp)
            straight = (q1[0] - q0[0]) * cp + (q1[1] - q0[1]) * sp
            if straight < -1e-6:
                continue
            a0 = (s0 * (phi - h0)) % _TWO_PI
            a1 = (s1 * (h1 - phi)) % _TWO_PI
            a0 = 0.0 if a0 > _TWO_PI - 1e-9 else a0
            a1 = 0.0 if a1 > _TWO_PI - 1e-9 else a1
            if a0 > max_sweep or a1 > max_sweep:
                continue
            length = r0 * a0 + r1 * a1 + max(0.0, straight)
            out.append(_Dubins(length, h0, c0, r0, s0, a0, phi, q0, q1, straight, c1, r1, s1, a1))
    return out


def _dubins_points(d: _Dubins, bow: float, end: np.ndarray) -> np.ndarray:
    """Control points along a turn-straight-turn path (about every 0.7 rad on the arcs), the
    straight bowed sideways by ``bow`` x its length; without the start, ending on ``end``."""
    r = min(d.r0, d.r1)
    n_straight = max(1, math.ceil(d.straight / (2.5 * r)), 3 if d.straight > 4 * r else 1)
    return _sample_dubins(
        d, bow * d.straight, end, math.ceil(d.a0 / 0.7), n_straight, math.ceil(d.a1 / 0.7)
    )


def _sample_dubins(d: _Dubins, bow_px: float, end: np.ndarray, n0: int, nl: int, n1: int):
    """``n0`` points on the first arc, ``nl`` on the straight (bowed sideways by ``bow_px``,
    smoothly: zero at both ends), ``n1`` on the last arc; without the start, ending on
    ``end``."""
    parts = []
    if n0:
        th = d.h0 + d.s0 * d.a0 * np.arange(1, n0 + 1) / n0
        parts.append(
            np.column_stack(
                [d.c0[0] + d.s0 * d.r0 * np.sin(th), d.c0[1] - d.s0 * d.r0 * np.cos(th)]
            )
        )
    if d.straight > 1e-6:
        t = np.arange(1, nl + 1)[:, None] / nl
        q0, q1 = np.array(d.q0), np.array(d.q1)
        side = np.array([-math.sin(d.phi), math.cos(d.phi)])
        parts.append(q0 + t * (q1 - q0) + bow_px * np.sin(np.pi * t) ** 2 * side)
    if n1:
        th = d.phi + d.s1 * d.a1 * np.arange(1, n1 + 1) / n1
        parts.append(
            np.column_stack(
                [d.c1[0] + d.s1 * d.r1 * np.sin(th), d.c1[1] - d.s1 * d.r1 * np.cos(th)]
            )
        )
    pts = np.vstack(parts) if parts else end[None, :].copy()
    pts[-1] = end
    return pts


@dataclass(frozen=True)
class _Style:
    """How one candidate cable wanders."""

    band: tuple[float, float]
    """Vertical band (y0, y1) its waypoints are drawn in."""
    wander: float
    """Horizontal scatter of the waypoints around their even left-to-right spacing, px."""
    heading_sd: float
    """Scatter of a waypoint's heading around the direction of travel, radians."""
    leg_scale: float
    """Longer legs between waypoints (> 1) make a calmer cable, shorter ones a busier one."""
    radii: tuple[float, float]
    detour: float
    """Chance of taking a longer (loopier) turn-straight-turn path than the shortest."""
    max_sweep: float


def _bridge(rng: np.random.Generator, pose0: Pose, pose1: Pose, style: _Style, box: Box):
    """Control points from pose0 to pose1 along a random turn-straight-turn path in ``box``,
    or None if none fits."""
    return _turn_straight_turn(
        rng,
        pose0,
        pose1,
        style,
        lambda d, bow: _dubins_points(d, bow, pose1[0]),
        lambda pts: _inside(pts, box),
    )


def _turn_straight_turn(rng, pose0: Pose, pose1: Pose, style: _Style, points_of, fits):
    """The first random turn-straight-turn path from pose0 to pose1 whose points
    (``points_of(path, bow)``) ``fits``; None if none does. Tries the style's radii, then the
    tightest, then a longer sweep."""
    lo, hi = style.radii
    attempts = (
        (rng.uniform(lo, hi), rng.uniform(lo, hi), style.max_sweep),
        (lo, lo, style.max_sweep),
        (lo, lo, 1.7 * math.pi),
    )
    for r0, r1, sweep in attempts:
        options = sorted(_dubins_options(pose0, pose1, r0, r1, sweep), key=lambda d: d.length)
        if len(options) > 1 and rng.random() < style.detour:
            options.insert(0, options.pop(int(rng.integers(1, len(options)))))
        bow = rng.uniform(-0.12, 0.12)
        for d in options:
            pts = points_of(d, bow)
            if fits(pts):
                return pts
    return None


@dataclass(frozen=True, eq=False)
class _Block:
    """Control points that make a cable run over/alongside an earlier one at a shallow angle."""

    host: int
    points: np.ndarray
    """Lead-in point, the overlap points, lead-out point."""
    centre: np.ndarray

    @property
    def entry(self) -> Pose:
        d = self.points[1] - self.points[0]
        return self.points[0], math.atan2(d[1], d[0])

    @property
    def exit(self) -> Pose:
        d = self.points[-1] - self.points[-2]
        return self.points[-1], math.atan2(d[1], d[0])


def _make_block(
    rng: np.random.Generator,
    host: int,
    host_path: np.ndarray,
    avoid: np.ndarray,
    width: float,
    box: Box,
) -> _Block | None:
    """A shallow overlap along ``host_path`` (evenly sampled), away from the points ``avoid``
    (earlier crossings), where the host is fairly straight; None if none fits."""
    s = _arc_length(host_path)
    length = s[-1]
    heading = np.unwrap(np.arctan2(*np.diff(host_path, axis=0).T[::-1]))
    for _ in range(25):
        s0 = rng.uniform(0.18, 0.82) * length
        centre = np.array([np.interp(s0, s, host_path[:, 0]), np.interp(s0, s, host_path[:, 1])])
        if len(avoid) and np.min(np.hypot(*(avoid - centre).T)) < 16 * width:
            continue
        h = rng.uniform(2.2, 3.0) * width
        span_s = s0 + (np.arange(5) - 2.0) * h
        ext = rng.uniform(4.0, 8.0) * width
        if span_s[0] - ext < 0 or span_s[-1] + ext > length:
            continue
        k0, k1 = np.searchsorted(s, [span_s[0] - ext, span_s[-1] + ext])
        if np.abs(np.diff(heading[max(0, k0 - 1) : k1])).sum() > (k1 - k0) * 1.9 / (12 * width):
            continue  # the host bends too much here
        side = rng.choice([-1.0, 1.0])
        if rng.random() < 0.7:  # crosses over at a shallow angle
            a0 = rng.uniform(0.5, 0.85) * width * side
            offsets = np.linspace(a0, -a0 * rng.uniform(0.7, 1.0), 5)
        else:  # runs alongside, touching or partly on top
            offsets = np.full(5, rng.uniform(0.35, 0.7) * width * side)
        px = np.interp(span_s, s, host_path[:, 0])
        py = np.interp(span_s, s, host_path[:, 1])
        tang = np.column_stack([np.gradient(px), np.gradient(py)])
        tang /= np.maximum(np.hypot(tang[:, 0], tang[:, 1]), 1e-9)[:, None]
        normal = np.column_stack([-tang[:, 1], tang[:, 0]])
        pts = np.column_stack([px, py]) + offsets[:, None] * normal
        pre = pts[0] - tang[0] * ext + normal[0] * offsets[0] * rng.uniform(1.0, 2.5)
        post = pts[-1] + tang[-1] * ext + normal[-1] * offsets[-1] * rng.uniform(1.0, 2.5)
        pts = np.vstack([pre, pts, post])
        # Mostly run it left to right, the way the guest cable drifts.
        if (pts[-1, 0] < pts[0, 0]) == (rng.random() < 0.8):
            pts = pts[::-1].copy()
        if _inside(pts, box):
            return _Block(host, pts, centre)
    return None


@dataclass(frozen=True, eq=False)
class _Candidate:
    ctrl: np.ndarray
    poly: _Poly
    """The curve, coarsely sampled."""
    blocks: list[_Block]
    tight: int = 0
    """Wild cables: how many tight shapes (hairpins, teardrops, S-bends, curls) it has."""


def _random_style(
    rng: np.random.Generator, layout: _Layout, width: float, wild: bool = False
) -> _Style:
    """How a candidate cable wanders; ``wild`` allows turns down to WILD_TURN_RADIUS_WIDTHS."""
    x0, y0, x1, y1 = layout.region
    height = (y1 - y0) * rng.uniform(0.6, 1.0)
    top = y0 + rng.uniform(0.0, y1 - y0 - height)
    r_min = (WILD_TURN_RADIUS_WIDTHS if wild else MIN_TURN_RADIUS_WIDTHS) * width
    band = (top, top + height)
    wander = rng.uniform(0.08, 0.3) * (x1 - x0)
    heading_sd = rng.uniform(0.4, 1.8)
    leg_scale = rng.uniform(0.8, 1.8)
    if wild:
        r_max = rng.uniform(5.0, 14.0) * width
    else:
        r_max = max(1.01 * r_min, rng.uniform(6.0, 16.0) * width)
    return _Style(
        band=band,
        wander=wander,
        heading_sd=heading_sd,
        leg_scale=leg_scale,
        radii=(r_min, r_max),
        detour=rng.uniform(0.0, 0.4),
        max_sweep=rng.uniform(0.9, 1.35) * math.pi,
    )


def _waypoints(
    rng: np.random.Generator, k: int, start: Pose, end: Pose, style: _Style, region: Box
) -> list[Pose]:
    """``k`` oriented waypoints drifting from start to end, scattered by the style."""
    x0, _, x1, _ = region
    sx, ex = start[0][0], end[0][0]
    xs = sx + (ex - sx) * np.arange(1, k + 1) / (k + 1) + rng.uniform(-1, 1, k) * style.wander
    xs = np.clip(xs, x0, x1)
    ys = rng.uniform(*style.band, k)
    pts = np.column_stack([xs, ys])
    prev = np.vstack([start[0], pts[:-1]])
    travel = np.arctan2(pts[:, 1] - prev[:, 1], pts[:, 0] - prev[:, 0])
    heads = travel + rng.normal(0.0, style.heading_sd, k)
    return [(pts[j], float(heads[j])) for j in range(k)]


def _candidate(
    rng: np.random.Generator,
    layout: _Layout,
    cable: int,
    blocks: list[_Block],
    length_range: tuple[float, float],
    width: float,
) -> _Candidate | None:
    """One random cable from its left connector to its right one, or None if rejected."""
    c0, c1 = layout.starts[cable], layout.ends[cable]
    d0 = 0.8 * layout.plug_length + rng.uniform(1.5, 3.0) * width
    d1 = 0.8 * layout.plug_length + rng.uniform(1.5, 3.0) * width
    head = np.array([c0, c0, c0, c0 + (d0, 0.0)])
    tail = np.array([c1 - (d1, 0.0), c1, c1, c1])
    start: Pose = (c0 + (d0 + rng.uniform(4.0, 8.0) * width, 0.0), 0.0)
    end: Pose = (c1 - (d1 + rng.uniform(4.0, 8.0) * width, 0.0), 0.0)
    style = _random_style(rng, layout, width)
    lo_len, hi_len = length_range
    target = rng.uniform(lo_len, hi_len)
    span = end[0][0] - start[0][0]
    leg = style.leg_scale * math.hypot(span / 6, 0.4 * (style.band[1] - style.band[0]))
    k = max(1, round(target / leg))
    k = max(0 if blocks else 1, min(k, 40) - len(blocks))
    for _ in range(10):
        items: list[Pose | _Block] = list(_waypoints(rng, k, start, end, style, layout.region))
        for blk in blocks:  # a block goes where the drift passes its place
            xs = np.array([start[0][0]] + [_item_x(it) for it in items])
            items.insert(int(np.searchsorted(xs, blk.centre[0])), blk)
        ctrl = _chain(rng, layout, style, start, end, items, head, tail)
        if ctrl is None:
            return None
        length = float(_arc_length(ctrl)[-1])
        if length < lo_len:
            k += 1
        elif length > hi_len:
            if k <= (0 if blocks else 1):
                return None
            k -= 1
        else:
            pts, curv = _bspline(ctrl, spacing=max(4.0, 0.9 * width))
            if curv.max() * MIN_BEND_RADIUS_WIDTHS * width > 1.0:
                logger.debug("cable %d: candidate bends at %.1f px radius", cable, 1 / curv.max())
                return None
            return _Candidate(ctrl, _Poly(pts), blocks)
    return None


def _item_x(item: Pose | _Block) -> float:
    return float(item.centre[0] if isinstance(item, _Block) else item[0][0])


def _chain(
    rng: np.random.Generator,
    layout: _Layout,
    style: _Style,
    start: Pose,
    end: Pose,
    items: list[Pose | _Block],
    head: np.ndarray,
    tail: np.ndarray,
) -> np.ndarray | None:
    """The control polygon head -> start -> items -> end -> tail, or None if a link fails."""
    seq = [head, start[0][None, :]]
    pose = start
    for idx in range(len(items) + 1):
        item = items[idx] if idx < len(items) else end
        goal = item.entry if isinstance(item, _Block) else item
        part = _bridge(rng, pose, goal, style, layout.inner)
        for _retry in range(4):
            if part is not None or isinstance(item, _Block) or idx == len(items):
                break
            goal = (goal[0], rng.uniform(0.0, _TWO_PI))  # same place, another heading
            items[idx] = goal
            part = _bridge(rng, pose, goal, style, layout.inner)
        if part is None:
            return None
        seq.append(part)
        if isinstance(item, _Block):
            seq.append(item.points[1:])
            pose = item.exit
        else:
            pose = goal
    seq.append(tail)
    return _thin(np.vstack(seq), 0.4 * style.radii[0])


def _thin(ctrl: np.ndarray, min_leg: float) -> np.ndarray:
    """Drop interior control points closer than ``min_leg`` to the last kept one (a very
    short leg between long ones puts a kink into the B-spline); the clamped ends stay."""
    keep = [0, 1, 2, 3]
    for i in range(4, len(ctrl) - 4):
        if math.dist(ctrl[i], ctrl[keep[-1]]) >= min_leg:
            keep.append(i)
    keep += list(range(len(ctrl) - 4, len(ctrl)))
    return ctrl[keep]


def _fallback(layout: _Layout, cable: int, width: float) -> _Candidate:
    """A plain gentle curve from connector to connector (only if random sampling fails)."""
    c0, c1 = layout.starts[cable], layout.ends[cable]
    d = 0.8 * layout.plug_length + 2.0 * width
    ctrl = np.array([c0, c0, c0, c0 + (d, 0.0), 0.5 * (c0 + c1), c1 - (d, 0.0), c1, c1, c1])
    return _Candidate(ctrl, _Poly(_bspline(ctrl, spacing=max(4.0, 0.9 * width))[0]), [])


# ---------------------------------------------------------------------------------------------
# Wild cable curves (SceneSpec.curve_style == "wild")
# ---------------------------------------------------------------------------------------------
#
# A wild cable is put together from exact G1 pieces: the straight lead out of each plug,
# turn-straight-turn bridges (gentle, radius >= 3 widths), the overlap blocks, and tight
# "features" (hairpins, teardrop loops, sharp S-bends, curls at the plug) whose curvature rises
# and falls smoothly (raised-cosine ramps) to a peak of 1 / (0.67..1.5 widths). The whole is
# resampled every 0.3 widths and smoothed by a cubic B-spline through those points, which
# makes it C2 and hardly changes it; a candidate that bends tighter than 0.6 widths (the
# smoothing tightens a bend by a few per cent) is dropped.

_WILD_STEP = 0.25
"""Sampling step of the pieces of a wild cable, cable widths."""
_WILD_CTRL = 0.3
"""B-spline control point spacing of a wild cable, cable widths."""
_WILD_TIP_RADII = (0.67, 1.5)
"""Peak-curvature radius range of the tight bends, cable widths."""
_WILD_SELF_WEIGHT = 0.5
"""A wild cable's self crossings relative to one pair's (for ``_crossing_share``)."""
_WILD_MIN_TIGHT = 2
"""Tight shapes a wild cable should have at least (a candidate with fewer scores worse)."""
_WILD_CANDIDATES = 8
"""Candidates drawn per wild cable (up to twice as many while none crosses about right)."""


@dataclass(frozen=True, eq=False)
class _WildArea:
    """Where a wild cable may run: ``box`` (like ``_Layout.inner`` but reaching to 0.7 widths
    off the plug tips), and beside it the strips along the hubs' inner edges (for cables that
    curl back over the hub edge), but not in front of a plug."""

    box: Box
    edges: tuple[float, float]
    """Smallest x on the left, largest x on the right (0.8 widths off the hub edges)."""
    plug_ys: tuple[np.ndarray, np.ndarray]
    """Connector y on the left and on the right."""
    clear: float
    """How far off a connector's axis a cable in a strip must stay."""

    def holds(self, pts: np.ndarray) -> bool:
        """Whether every point lies in the area."""
        x0, y0, x1, y1 = self.box
        x, y = pts[:, 0], pts[:, 1]
        if not np.all((y >= y0) & (y <= y1) & (x >= self.edges[0]) & (x <= self.edges[1])):
            return False
        for strip, ys in ((x < x0, self.plug_ys[0]), (x > x1, self.plug_ys[1])):
            if strip.any() and np.min(np.abs(y[strip, None] - ys[None, :])) < self.clear:
                return False
        return True


def _wild_area(layout: _Layout, w: float) -> _WildArea:
    """The area of a scene's wild cables (``w``: the cable width)."""
    x0, y0, x1, y1 = layout.inner
    return _WildArea(
        box=(x0 - 0.8 * w, y0, x1 + 0.8 * w, y1),
        edges=(
            float(layout.starts[:, 0].min()) - 1.0 + 0.8 * w,
            float(layout.ends[:, 0].max()) + 1.0 - 0.8 * w,
        ),
        plug_ys=(layout.starts[:, 1].copy(), layout.ends[:, 1].copy()),
        clear=0.5 * layout.plug_width + 0.75 * w,
    )


Bend = tuple[float, float, float]
"""(signed turn in radians, smallest radius, share of the bend spent ramping the curvature)."""


def _bends_path(parts: list[float | Bend], ds: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A curve from the origin heading along +x, made of straights (a float: the length) and
    bends. In a bend the curvature ramps up (raised cosine), may hold at 1 / radius, and ramps
    down again, turning by exactly the given angle. Returns the points (``ds`` apart), the
    heading at every point, and the curvature of every step."""
    chunks = []
    for part in parts:
        if isinstance(part, tuple):
            turn, radius, ramp = part
            total = abs(turn) * radius  # ramp + plateau length
            n_ramp = max(2, round(min(max(ramp, 0.05), 1.0) * total / ds))
            n_flat = max(0, round(total / ds) - n_ramp)
            up = 0.5 - 0.5 * np.cos(np.pi * (np.arange(n_ramp) + 0.5) / n_ramp)
            g = np.concatenate([up, np.ones(n_flat), up[::-1]])
            chunks.append(g * (turn / (g.sum() * ds)))
        elif part > 0:
            chunks.append(np.zeros(max(1, round(part / ds))))
    kappa = np.concatenate(chunks) if chunks else np.zeros(1)
    heading = np.concatenate([[0.0], np.cumsum(kappa * ds)])
    mid = 0.5 * (heading[1:] + heading[:-1])
    steps = np.column_stack([np.cos(mid), np.sin(mid)]) * ds
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)]), heading, kappa


def _mirrored(parts: list[float | Bend]) -> list[float | Bend]:
    """The same shape turning the other way."""
    return [(-p[0], p[1], p[2]) if isinstance(p, tuple) else p for p in parts]


def _sense(rng: np.random.Generator) -> float:
    return 1.0 if rng.random() < 0.5 else -1.0


def _tip_bend(rng: np.random.Generator, turn: float, w: float) -> Bend:
    return (turn, rng.uniform(*_WILD_TIP_RADII) * w, rng.uniform(0.3, 1.0))


def _hairpin(rng: np.random.Generator, w: float) -> list[float | Bend]:
    """Doubling back: legs that open out at up to 50 degrees from a tight tip."""
    turn = _sense(rng) * rng.uniform(0.72, 0.97) * math.pi
    return [rng.uniform(1.5, 5.0) * w, _tip_bend(rng, turn, w), rng.uniform(2.5, 6.0) * w]


def _teardrop(rng: np.random.Generator, w: float, ds: float) -> list[float | Bend] | None:
    """A loop with a tight tip and broad shoulders whose legs cross at its neck at 30-80
    degrees, the legs going on 2-4 widths past the crossing; None if the legs miss."""
    s = _sense(rng)
    total = rng.uniform(1.17, 1.45) * math.pi
    tip = rng.uniform(0.5, 0.8) * math.pi
    share = rng.uniform(0.35, 0.65)
    bends: list[float | Bend] = [
        (s * (total - tip) * share, rng.uniform(2.2, 4.0) * w, rng.uniform(0.5, 1.0)),
        _tip_bend(rng, s * tip, w),
        (s * (total - tip) * (1 - share), rng.uniform(2.2, 4.0) * w, rng.uniform(0.5, 1.0)),
    ]
    pts, heading, _ = _bends_path(bends, ds)
    (ex, ey), h = pts[-1], heading[-1]
    if abs(math.sin(h)) < 1e-3:
        return None
    t = -ey / math.sin(h)  # the exit leg meets the entry line (y = 0) at (x, 0)
    x = ex + t * math.cos(h)
    if t <= 0 or x >= 0:
        return None
    return [-x + rng.uniform(2.0, 4.0) * w, *bends, t + rng.uniform(2.0, 4.0) * w]


def _zigzag(rng: np.random.Generator, w: float) -> list[float | Bend]:
    """An S-bend of two sharp turns (90-150 degrees each) the opposite ways."""
    s = _sense(rng)
    return [
        rng.uniform(1.0, 3.0) * w,
        _tip_bend(rng, s * rng.uniform(0.5, 0.85) * math.pi, w),
        rng.uniform(1.5, 5.0) * w,
        _tip_bend(rng, -s * rng.uniform(0.5, 0.85) * math.pi, w),
        rng.uniform(1.5, 4.0) * w,
    ]


def _curl(rng: np.random.Generator, w: float, s: float, back: float) -> list[float | Bend]:
    """Curling straight back after the plug, towards the hub edge (up to ``back`` x 4.5
    widths), then away again sideways."""
    return [
        (s * rng.uniform(0.85, 1.0) * math.pi, rng.uniform(0.9, 1.5) * w, rng.uniform(0.3, 1.0)),
        back * rng.uniform(0.5, 4.5) * w,
        (-s * rng.uniform(0.3, 0.75) * math.pi, rng.uniform(1.0, 2.2) * w, rng.uniform(0.4, 1.0)),
        rng.uniform(1.0, 3.0) * w,
    ]


@dataclass(frozen=True, eq=False)
class _Feature:
    """A tight shape of a wild cable (hairpin, teardrop, S-bend, curl), placed in the image."""

    points: np.ndarray
    """Dense points from the entry to the exit."""
    entry_heading: float
    exit_heading: float
    centre: np.ndarray

    @property
    def entry(self) -> Pose:
        return self.points[0], self.entry_heading

    @property
    def exit(self) -> Pose:
        return self.points[-1], self.exit_heading


def _rotation(h: float) -> np.ndarray:
    c, s = math.cos(h), math.sin(h)
    return np.array([[c, -s], [s, c]])


def _place(parts: list[float | Bend], pose: Pose, ds: float) -> _Feature:
    """The shape entered at ``pose``."""
    pts, heading, _ = _bends_path(parts, ds)
    p, h = pose
    world = p + pts @ _rotation(h).T
    return _Feature(world, h, h + float(heading[-1]), world.mean(axis=0))


def _anchored(
    rng: np.random.Generator, parts: list[float | Bend], host: np.ndarray, w: float, ds: float
) -> _Feature:
    """The shape placed so that its tip (the point of highest curvature) meets the ``host``
    cable about head-on: stopping just short of it (the tubes touch) or poking through it."""
    pts, heading, kappa = _bends_path(parts, ds)
    i = int(np.argmax(np.abs(kappa)))
    th = 0.5 * (heading[i] + heading[i + 1])
    outward = -math.copysign(1.0, kappa[i]) * np.array([-math.sin(th), math.cos(th)])
    tip_local = 0.5 * (pts[i] + pts[i + 1])
    s = _arc_length(host)
    j = int(np.clip(np.searchsorted(s, rng.uniform(0.12, 0.88) * s[-1]), 1, len(host) - 2))
    t = host[j + 1] - host[j - 1]
    normal = np.array([-t[1], t[0]]) / max(float(np.hypot(*t)), 1e-9) * _sense(rng)
    normal = _rotation(rng.uniform(-0.35, 0.35)) @ normal
    if rng.random() < 0.5:
        tip = host[j] + normal * rng.uniform(1.5, 3.0) * w  # through the host
    else:
        tip = host[j] - normal * rng.uniform(0.95, 1.2) * w  # touching it
    h = math.atan2(normal[1], normal[0]) - math.atan2(outward[1], outward[0])
    rot = _rotation(h)
    world = tip - rot @ tip_local + pts @ rot.T
    return _Feature(world, h, h + float(heading[-1]), world.mean(axis=0))


def _free_feature(
    rng: np.random.Generator, pose: Pose, w: float, ds: float, area: _WildArea
) -> _Feature | None:
    """A random hairpin, teardrop or S-bend entered at ``pose`` (a hairpin or teardrop maybe
    entered backwards, so that the cable leaves it along the pose), or None if none fits."""
    for attempt in range(3):
        kind = rng.random()
        if kind < 0.4:
            parts = _hairpin(rng, w)
        elif kind < 0.7:
            parts = _teardrop(rng, w, ds)
        else:
            parts = _zigzag(rng, w)
        if parts is None:
            continue
        h = pose[1] + (math.pi if kind < 0.7 and rng.random() < 0.5 else 0.0)
        h += rng.uniform(-1.0, 1.0) * attempt  # later attempts: other headings too
        for shape in (parts, _mirrored(parts)):
            feat = _place(shape, (pose[0], h), ds)
            if area.holds(feat.points):
                return feat
    return None


def _dubins_dense(d: _Dubins, bow: float, end: np.ndarray, step: float, r_min: float) -> np.ndarray:
    """Points about every ``step`` along a turn-straight-turn path, without the start, ending
    on ``end``; the straight is bowed sideways by up to ``bow`` x its length, smoothly (its
    ends keep their heading) and no tighter than ``r_min``."""
    limit = d.straight / (2 * math.pi**2 * r_min) if d.straight > 1e-6 else 0.0
    return _sample_dubins(
        d,
        float(np.clip(bow, -limit, limit)) * d.straight,
        end,
        math.ceil(d.r0 * d.a0 / step),
        math.ceil(d.straight / step),
        math.ceil(d.r1 * d.a1 / step),
    )


def _wild_bridge(
    rng: np.random.Generator, pose0: Pose, pose1: Pose, style: _Style, area: _WildArea, step: float
) -> np.ndarray | None:
    """Dense points from pose0 (left out) to pose1 along a random turn-straight-turn path in
    the area, or None if none fits."""
    lo = style.radii[0]
    return _turn_straight_turn(
        rng,
        pose0,
        pose1,
        style,
        lambda d, bow: _dubins_dense(d, bow, pose1[0], step, lo),
        area.holds,
    )


def _block_curve(blk: _Block, step: float) -> np.ndarray:
    """An overlap block's points smoothed into a curve from its entry to its exit."""
    p = blk.points
    return _bspline(np.vstack([p[:1], p[:1], p, p[-1:], p[-1:]]), spacing=step)[0]


def _wild_chain(
    rng: np.random.Generator,
    style: _Style,
    area: _WildArea,
    start: Pose,
    end: Pose,
    items: list[Pose | _Block | _Feature],
    step: float,
    block_curves: dict[int, np.ndarray],
) -> tuple[list[np.ndarray], int] | None:
    """Dense pieces from ``start`` through the items to ``end`` and how many features were
    left out (those that no bridge reached), or None if another link fails.
    ``block_curves``: the blocks' curves by ``id``."""
    seq = []
    dropped = 0
    pose = start
    for idx in range(len(items) + 1):
        item = items[idx] if idx < len(items) else None
        if item is None:
            goal = end
        elif isinstance(item, (_Block, _Feature)):
            goal = item.entry
        else:
            goal = item
        part = _wild_bridge(rng, pose, goal, style, area, 2.5 * step)
        if part is None and item is not None and not isinstance(item, (_Block, _Feature)):
            for _retry in range(4):  # same place, another heading
                goal = (goal[0], rng.uniform(0.0, _TWO_PI))
                part = _wild_bridge(rng, pose, goal, style, area, 2.5 * step)
                if part is not None:
                    break
        if part is None:
            if isinstance(item, _Feature):
                dropped += 1
                continue
            return None
        seq.append(part)
        if isinstance(item, _Block):
            seq.append(block_curves[id(item)][1:])
            pose = item.exit
        elif isinstance(item, _Feature):
            seq.append(item.points[1:])
            pose = item.exit
        else:
            pose = goal
    return seq, dropped


def _curl_sense(layout: _Layout, cable: int, side: int, w: float) -> float:
    """Which way (+1: towards +y) a curl at the cable's end on ``side`` should go: away from
    a neighbouring connector on one side only, else either way."""
    ends = layout.starts if side == 0 else layout.ends
    dy = np.delete(ends[:, 1] - ends[cable, 1], cable)
    dx = np.delete(np.abs(ends[:, 0] - ends[cable, 0]), cable)
    near = dy[(dx < 2 * w) & (np.abs(dy) < 6 * w)]
    above, below = bool(np.any(near < 0)), bool(np.any(near > 0))
    if above != below:
        return 1.0 if above else -1.0
    return 0.0


@dataclass(frozen=True, eq=False)
class _WildEnds:
    """The fixed ends of a wild cable: the leads out of its plugs, maybe curls."""

    head: list[np.ndarray]
    """Dense pieces from the left connector to ``start``."""
    tail: list[np.ndarray]
    """Dense pieces after ``end`` to the right connector."""
    start: Pose
    end: Pose
    curls: int


def _wild_ends(
    rng: np.random.Generator, layout: _Layout, cable: int, area: _WildArea, w: float, ds: float
) -> _WildEnds:
    """Leads straight out of both plugs (0.8-2.8 widths past the plug tips), each curling
    back towards its hub edge with a chance of 0.3."""
    c0, c1 = layout.starts[cable], layout.ends[cable]
    reach = 0.8 * layout.plug_length
    curls = [rng.random() < 0.3, rng.random() < 0.3]
    d0, d1 = (reach + rng.uniform(*((1.2, 2.8) if c else (0.8, 2.5))) * w for c in curls)
    lead0 = c0 + np.linspace(0.0, d0, math.ceil(d0 / ds) + 1)[:, None] * (1.0, 0.0)
    lead1 = c1 - np.linspace(d1, 0.0, math.ceil(d1 / ds) + 1)[:, None] * (1.0, 0.0)
    start: Pose = (lead0[-1], 0.0)
    end: Pose = (lead1[0], 0.0)
    head, tail = [lead0], [lead1[1:]]
    made = 0
    for side, curl in enumerate(curls):
        if not curl:
            continue
        s = _curl_sense(layout, cable, side, w)
        s = s if s and rng.random() < 0.7 else _sense(rng)  # +1: towards +y
        pose: Pose = start if side == 0 else (end[0], math.pi)  # out of the plug
        for back in (1.0, 0.6, 0.3, 0.1):
            feat = _place(_curl(rng, w, s if side == 0 else -s, back), pose, ds)
            if area.holds(feat.points):
                made += 1
                if side == 0:
                    head.append(feat.points[1:])
                    start = feat.exit
                else:
                    tail.insert(0, feat.points[::-1][1:])
                    end = (feat.points[-1], feat.exit_heading + math.pi)
                break
    return _WildEnds(head, tail, start, end, made)


def _wild_items(
    rng: np.random.Generator,
    waypoints: list[Pose],
    n_free: int,
    extra: list[_Block | _Feature],
    start: Pose,
    area: _WildArea,
    w: float,
) -> list[Pose | _Block | _Feature]:
    """The waypoints, up to ``n_free`` of them turned into tight features, with the blocks
    and anchored features of ``extra`` inserted where the drift passes their place."""
    items: list[Pose | _Block | _Feature] = list(waypoints)
    for j in rng.permutation(len(items))[:n_free]:
        feat = _free_feature(rng, waypoints[j], w, _WILD_STEP * w, area)
        if feat is not None:
            items[j] = feat
    for it in extra:
        xs = np.array([start[0][0]] + [_wild_item_x(x) for x in items])
        items.insert(int(np.searchsorted(xs, it.centre[0])), it)
    return items


def _wild_touch(
    rng: np.random.Generator, hosts: list[np.ndarray], area: _WildArea, w: float
) -> _Feature | None:
    """A hairpin or teardrop whose tip touches or pokes through an earlier cable."""
    ds = _WILD_STEP * w
    for _try in range(3):
        host = hosts[int(rng.integers(0, len(hosts)))]
        parts = _hairpin(rng, w) if rng.random() < 0.5 else _teardrop(rng, w, ds)
        if parts is not None:
            feat = _anchored(rng, parts, host, w, ds)
            if area.holds(feat.points):
                return feat
    return None


def _wild_candidate(
    rng: np.random.Generator,
    layout: _Layout,
    cable: int,
    blocks: list[_Block],
    length_range: tuple[float, float],
    width: float,
    hosts: list[np.ndarray],
) -> _Candidate | None:
    """One random wild cable from its left connector to its right one, or None if rejected.

    Like ``_candidate``: oriented waypoints drifting from left to right, joined by gentle
    turn-straight-turn paths, with the overlap blocks on the way; in addition 2-4 waypoints
    become hairpins, teardrops or sharp S-bends, the plugs may have curls, and (with a chance
    of 0.8) a hairpin or teardrop tip meets one of the earlier cables ``hosts`` (evenly
    sampled).
    """
    w = width
    ds = _WILD_STEP * w
    area = _wild_area(layout, w)
    ends = _wild_ends(rng, layout, cable, area, w, ds)
    start, end = ends.start, ends.end
    style = _random_style(rng, layout, w, wild=True)
    lo_len, hi_len = length_range
    target = rng.uniform(lo_len, hi_len)
    span = end[0][0] - start[0][0]
    leg = style.leg_scale * math.hypot(span / 6, 0.4 * (style.band[1] - style.band[0]))
    n_free = int(rng.integers(2, 5))
    touch = bool(hosts) and rng.random() < 0.8
    k_min = 0 if blocks or touch else 1
    k = max(k_min, min(round(0.75 * target / leg), 40) - len(blocks))
    curves = {id(b): _block_curve(b, ds) for b in blocks}
    extra: list[_Block | _Feature] = list(blocks)
    feat = _wild_touch(rng, hosts, area, w) if touch else None
    if feat is not None:
        extra.append(feat)
    for _ in range(10):
        waypoints = _waypoints(rng, k, start, end, style, layout.region)
        items = _wild_items(rng, waypoints, n_free, extra, start, area, w)
        chain = _wild_chain(rng, style, area, start, end, items, ds, curves)
        if chain is None:
            return None
        seq, dropped = chain
        path = np.vstack(ends.head + seq + ends.tail)
        length = float(_arc_length(path)[-1])
        if not lo_len <= length <= hi_len:
            # Fewer or more waypoints, in proportion to the length missing (or, with as few
            # as can be, another draw).
            change = round((target - length) * (k + 1) / length)
            change = change or (1 if length < lo_len else -1)
            k = max(k_min, k + int(np.clip(change, -3, 3)))
            continue
        path = _resample(path, _WILD_CTRL * w)
        ctrl = np.vstack([path[:1], path[:1], path, path[-1:], path[-1:]])
        pts, curv = _bspline(ctrl, spacing=_WILD_CTRL * w)
        if curv.max() * WILD_MIN_BEND_RADIUS_WIDTHS * w > 1.0:
            logger.debug("cable %d: candidate bends at %.1f px radius", cable, 1 / curv.max())
            return None
        tight = sum(isinstance(it, _Feature) for it in items) - dropped + ends.curls
        return _Candidate(ctrl, _Poly(_resample(pts, 0.6 * w)), blocks, tight)
    return None


def _wild_item_x(item: Pose | _Block | _Feature) -> float:
    return float(item[0][0] if isinstance(item, tuple) else item.centre[0])


def _crossing_share(i: int, n: int, self_weight: float = 0.3) -> float:
    """Expected fraction of a scene's crossings present once cables 0..i are laid
    (``self_weight``: a cable's self crossings relative to one pair's, measured)."""
    done = (i + 1) * self_weight + (i + 1) * i / 2
    return done / (n * self_weight + n * (n - 1) / 2)


def _score(
    cand: _Candidate,
    chosen: list[_Candidate],
    width: float,
    min_bend_widths: float = MIN_BEND_RADIUS_WIDTHS,
) -> tuple[int, int, np.ndarray]:
    """(crossings the candidate adds, accidental tangential ones, crossing points).

    Crossings are counted as ``count_crossings`` does, on the coarse curves. A tangential
    crossing is accidental unless it lies at one of the candidate's own overlap blocks.
    """
    centres = np.array([b.centre for b in cand.blocks]).reshape(-1, 2)
    # A loop is at least 2 pi x the smallest bend radius long: no self crossing within that.
    arc = cand.poly.arc
    step = float(arc[-1]) / max(1, len(arc) - 1)
    self_gap = max(0, int(2 * math.pi * min_bend_widths * width / (step * _CHUNK)) - 1)
    events = _pair_events(cand.poly, None, (0, 0), width, 20.0, self_gap)
    for other in chosen:  # the earlier cable first, as count_crossings has it
        events += _pair_events(other.poly, cand.poly, (0, 0), width, 20.0)
    xy = np.array([e["xy"] for e in events]).reshape(-1, 2)
    tangential = xy[[e["tangential"] for e in events]] if events else xy
    if len(centres) and len(tangential):
        d = np.hypot(*(tangential[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
        accidental = int(np.sum(d.min(axis=1) > 12 * width))
    else:
        accidental = len(tangential)
    return len(events), accidental, xy


def _steer_length(
    lengths: tuple[float, float], full: tuple[float, float], cand: _Candidate, excess: float
) -> tuple[float, float]:
    """The length range for the next wild candidate: below this one's length if it crossed
    too often (``excess`` > 1), above if too rarely; at least 40% as wide as ``full``."""
    lo, hi = lengths
    got, span = float(cand.poly.arc[-1]), 0.4 * (full[1] - full[0])
    if excess > 1:
        hi = max(lo + span, min(hi, 0.97 * got))
    elif excess < -1:
        lo = min(hi - span, max(lo, 1.03 * got))
    return lo, hi


def _draw_blocks(
    rng: np.random.Generator,
    n_blocks: int,
    cable: int,
    dense: list[np.ndarray],
    hit_points: np.ndarray,
    width: float,
    box: Box,
    retries: int,
) -> list[_Block]:
    """Up to ``n_blocks`` overlaps of ``cable`` over random earlier cables, each tried on
    ``1 + retries`` random hosts."""
    blocks: list[_Block] = []
    for _ in range(n_blocks):
        avoid = np.vstack([hit_points, *(b.centre[None, :] for b in blocks)])
        for _try in range(1 + retries):
            host = int(rng.integers(0, cable))
            blk = _make_block(rng, host, dense[host], avoid, width, box)
            if blk is not None:
                blocks.append(blk)
                break
    return blocks


def _generate_cables(
    spec: SceneSpec, layout: _Layout, rng: np.random.Generator, n_candidates: int | None = None
) -> tuple[list[np.ndarray], int]:
    """Evenly sampled centrelines of all cables, and how many overlaps were made on purpose.

    ``n_candidates``: random curves drawn per cable (default 10, wild cables 8, and up to
    twice as many while none crosses about right: their crossing counts scatter more).
    """
    n, w = spec.n_cables, spec.cable_width_px
    wild = spec.curve_style == "wild"
    if n_candidates is None:
        n_candidates = _WILD_CANDIDATES if wild else 10
    nominal = CABLE_LENGTH_CM * spec.px_per_cm
    length_range = (CABLE_LENGTH_RANGE[0] * nominal, CABLE_LENGTH_RANGE[1] * nominal)
    # Guest cables of the overlaps: 1, 2, .. n-1 in turn, each over a random earlier cable.
    guests = [1 + k % (n - 1) for k in range(spec.tangential_target)] if n > 1 else []
    if spec.tangential_target and n < 2:
        logger.warning("tangential overlaps need at least 2 cables; none made")
    chosen: list[_Candidate] = []
    dense: list[np.ndarray] = []
    crossings = 0
    hit_points = np.zeros((0, 2))
    made = 0
    for i in range(n):
        want = spec.crossings_target * _crossing_share(i, n, _WILD_SELF_WEIGHT if wild else 0.3)
        n_blocks = guests.count(i)
        best: tuple[float, _Candidate, int, np.ndarray] | None = None
        tries = 0
        lengths = length_range  # wild: steered towards lengths that cross about right
        while tries < 6 * n_candidates and (
            best is None
            or tries < n_candidates
            or (wild and tries < 2 * n_candidates and best[0] > 2.5)
        ):
            tries += 1
            # Wild hosts have fewer calm stretches for an overlap: try more of them.
            blocks = _draw_blocks(
                rng, n_blocks, i, dense, hit_points, w, layout.inner, 3 if wild else 0
            )
            if wild:
                cand = _wild_candidate(rng, layout, i, blocks, lengths, w, dense)
            else:
                cand = _candidate(rng, layout, i, blocks, length_range, w)
            if cand is None:
                continue
            bend = WILD_MIN_BEND_RADIUS_WIDTHS if wild else MIN_BEND_RADIUS_WIDTHS
            count, bad, xy = _score(cand, chosen, w, bend)
            score = abs(crossings + count - want) + 6.0 * bad + 10.0 * (n_blocks - len(blocks))
            if wild:  # several tight shapes per cable
                score += 3.0 * max(0, _WILD_MIN_TIGHT - cand.tight)
                lengths = _steer_length(lengths, length_range, cand, crossings + count - want)
            if best is None or score < best[0]:
                best = (score, cand, count, xy)
            if best[0] <= 0.5 and tries >= 4:
                break  # as good as it gets
        if best is None:
            logger.warning("cable %d: no random curve fitted, drawing a plain one", i)
            cand, count, xy = _fallback(layout, i, w), 0, np.zeros((0, 2))
        else:
            _, cand, count, xy = best
        chosen.append(cand)
        dense.append(_resample(_bspline(cand.ctrl, spacing=0.5)[0], PATH_STEP_PX))
        crossings += count
        hit_points = np.vstack([hit_points, xy])
        made += len(cand.blocks)
        logger.debug("cable %d: %d crossings (want %.1f), %d overlaps", i, count, want, n_blocks)
    return dense, made


# ---------------------------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Look:
    """Random appearance of one scene."""

    table: float
    cable_centre: float
    cable_edge: float
    rim: float
    rim_alpha: float
    hub: float
    plug: float
    shadow_strength: float
    shadow_offset: tuple[float, float]
    shadow_blur: float
    light_angle: float
    white_balance: tuple[float, float, float]


def _sample_look(spec: SceneSpec, rng: np.random.Generator) -> _Look:
    """Grey levels, shading and light for a scene."""
    if spec.polarity == "light_on_dark":
        table = spec.table_level if spec.table_level is not None else rng.uniform(22, 80)
        cable = spec.cable_level if spec.cable_level is not None else rng.uniform(200, 242)
        centre = min(255.0, cable + rng.uniform(4, 14))
        edge = cable * rng.uniform(0.8, 0.9)
        hub = min(rng.uniform(8, 22), 0.6 * table)
    else:
        table = spec.table_level if spec.table_level is not None else rng.uniform(165, 220)
        cable = spec.cable_level if spec.cable_level is not None else rng.uniform(22, 65)
        centre = min(255.0, cable + rng.uniform(15, 35))
        edge = cable * rng.uniform(0.75, 0.9)
        hub = rng.uniform(6, 20)
    w = spec.cable_width_px
    ang = rng.uniform(0, _TWO_PI)
    off = rng.uniform(0.25, 0.6) * w
    gains = 1.0 + rng.uniform(-0.03, 0.03, 3)
    return _Look(
        table=float(table),
        cable_centre=float(centre),
        cable_edge=float(edge),
        rim=float(min(table, cable) * rng.uniform(0.35, 0.6)),
        rim_alpha=float(rng.uniform(0.5, 0.8)),
        hub=float(hub),
        plug=float(rng.uniform(165, 210)),
        shadow_strength=float(rng.uniform(0.18, 0.38)) if spec.shadow else 0.0,
        shadow_offset=(off * math.cos(ang), off * math.sin(ang)),
        shadow_blur=float(rng.uniform(0.35, 0.7) * w),
        light_angle=float(rng.uniform(0, _TWO_PI)),
        white_balance=(float(gains[0]), float(gains[1]), float(gains[2])),
    )


def _nonzero(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the non-zero pixels of a uint8 mask (cv2 is much faster at it)."""
    found = cv2.findNonZero(mask)
    if found is None:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    found = found.reshape(-1, 2)  # (N, 1, 2) or (N, 2) [x, y], by OpenCV version
    return found[:, 1], found[:, 0]


def _kernel(sigma: float) -> tuple[int, int]:
    """A Gaussian kernel size reaching 2.5 sigma."""
    k = 2 * math.ceil(2.5 * sigma) + 1
    return k, k


def _fixed(points: np.ndarray, origin: tuple[int, int] = (0, 0)) -> np.ndarray:
    """Points as cv2 fixed-point int32 coordinates relative to ``origin``."""
    rel = np.asarray(points, dtype=float) - np.asarray(origin, dtype=float)
    return np.round(rel * (1 << _SHIFT)).astype(np.int32)


def _for_drawing(path: np.ndarray) -> np.ndarray:
    """Every other point of an evenly sampled path (plenty for drawing), the end kept."""
    return path if len(path) < 4 else np.vstack([path[:-1:2], path[-1:]])


def _gaussian_noise(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Standard normal float32 noise, fast: uniform bytes through a 256-entry inverse CDF."""
    table = ndtri((np.arange(256) + 0.5) / 256.0).astype(np.float32)
    table /= table.std()
    return cv2.LUT(rng.integers(0, 256, size=shape, dtype=np.uint8), table)


def _plug_corners(tip: np.ndarray, direction: np.ndarray, length: float, width: float):
    """Corners of a plug that covers a cable's end at ``tip``, reaching 0.8 length along
    ``direction`` (away from its hub)."""
    d = direction / max(float(np.hypot(*direction)), 1e-9)
    n = np.array([-d[1], d[0]])
    a, b = tip - 0.2 * length * d, tip + 0.8 * length * d
    return np.array([a + n * width / 2, b + n * width / 2, b - n * width / 2, a - n * width / 2])


def _texture(rng: np.random.Generator, h_img: int, w_img: int) -> np.ndarray:
    """Zero-mean table texture of about unit amplitude: blotches plus fine grain."""
    low = rng.standard_normal((max(2, h_img // 90), max(2, w_img // 90))).astype(np.float32)
    fine = rng.standard_normal((max(2, h_img // 2), max(2, w_img // 2))).astype(np.float32)
    low = cv2.resize(low, (w_img, h_img), interpolation=cv2.INTER_CUBIC)
    fine = cv2.resize(fine, (w_img, h_img), interpolation=cv2.INTER_LINEAR)
    return cv2.addWeighted(low, 0.75, fine, 0.5, 0.0)


def _draw(
    spec: SceneSpec,
    look: _Look,
    rng: np.random.Generator,
    paths: list[np.ndarray],
    hubs: list[tuple[int, int, int, int]],
    plugs: list[np.ndarray],
    backdrop: Backdrop | None = None,
) -> np.ndarray:
    """Render paths (first at the bottom), hubs and plugs (corner arrays) as RGB uint8, on
    ``backdrop`` when given (its tint stays off the cables, hubs and plugs)."""
    h_img, w_img, w = spec.height, spec.width, spec.cable_width_px
    if backdrop is None:
        lum = np.full((h_img, w_img), look.table, dtype=np.float32)
        tint = None
    else:
        lum, tint = backdrop.lum.copy(), backdrop.tint.copy()
    if spec.texture_strength > 0 and backdrop is None:
        lum += np.float32(spec.texture_strength) * _texture(rng, h_img, w_img)
    thick = max(1, round(w))
    draw_paths = [_for_drawing(p) for p in paths]

    if look.shadow_strength > 0:
        shadow = np.zeros((h_img, w_img), dtype=np.uint8)
        dx, dy = look.shadow_offset
        for x0, y0, x1, y1 in hubs:
            hx, hy = 3.0 * dx, 3.0 * dy
            cv2.rectangle(
                shadow, (round(x0 + hx), round(y0 + hy)), (round(x1 + hx), round(y1 + hy)), 255, -1
            )
        if draw_paths:
            shifted = [_fixed(p + (dx, dy)) for p in draw_paths]
            cv2.polylines(shadow, shifted, False, 255, thick, cv2.LINE_AA, _SHIFT)
        shadow = cv2.GaussianBlur(shadow, _kernel(look.shadow_blur), look.shadow_blur)
        ys, xs = _nonzero(shadow)
        lum[ys, xs] *= 1.0 - np.float32(look.shadow_strength / 255.0) * shadow[ys, xs]

    for x0, y0, x1, y1 in hubs:
        cv2.rectangle(lum, (x0, y0), (x1, y1), look.hub, -1)
        inset = max(2, round(0.1 * (x1 - x0)))
        cv2.rectangle(lum, (x0 + inset, y0 + inset), (x1 - inset, y1 - inset), 0.8 * look.hub, -1)
        cv2.rectangle(lum, (x0, y0), (x1, y1), look.hub + 10.0, 1)
        if tint is not None:
            tint[y0 : y1 + 1, x0 : x1 + 1] = 1.0

    rim = max(1.0, 0.15 * w)
    core_sigma = max(0.3, 0.18 * w)
    pad = round(w + 2 * rim + 4 * core_sigma + 2)
    rim_alpha = np.float32(spec.rim_strength * look.rim_alpha / 255.0)
    shade = np.float32(spec.shading * (look.cable_centre - look.cable_edge) / 255.0)
    for path in draw_paths:
        x0 = max(0, math.floor(path[:, 0].min()) - pad)
        y0 = max(0, math.floor(path[:, 1].min()) - pad)
        x1 = min(w_img, math.ceil(path[:, 0].max()) + pad + 1)
        y1 = min(h_img, math.ceil(path[:, 1].max()) + pad + 1)
        if x1 <= x0 or y1 <= y0:
            continue
        pts = [_fixed(path, (x0, y0))]
        outer = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
        body = np.zeros_like(outer)
        core = np.zeros_like(outer)
        cv2.polylines(outer, pts, False, 255, max(1, round(w + 2 * rim)), cv2.LINE_AA, _SHIFT)
        cv2.polylines(body, pts, False, 255, thick, cv2.LINE_AA, _SHIFT)
        cv2.polylines(core, pts, False, 255, max(1, round(0.45 * w)), cv2.LINE_AA, _SHIFT)
        core = cv2.GaussianBlur(core, _kernel(core_sigma), core_sigma)
        ys, xs = _nonzero(outer)
        v = lum[y0 + ys, x0 + xs]
        v += rim_alpha * outer[ys, xs] * (look.rim - v)
        colour = look.cable_edge + shade * core[ys, xs]
        v += body[ys, xs] * np.float32(1 / 255.0) * (colour - v)
        lum[y0 + ys, x0 + xs] = v
        if tint is not None:
            t = tint[y0 + ys, x0 + xs]
            t += (outer[ys, xs, None] * np.float32(1 / 255.0)) * (1.0 - t)
            tint[y0 + ys, x0 + xs] = t

    for corners in plugs:
        cv2.fillConvexPoly(lum, _fixed(corners), 0.65 * look.plug, cv2.LINE_8, _SHIFT)
        mid = corners.mean(axis=0)
        cv2.fillConvexPoly(lum, _fixed(mid + 0.82 * (corners - mid)), look.plug, cv2.LINE_8, _SHIFT)
        if tint is not None:
            cv2.fillConvexPoly(tint, _fixed(corners), (1.0, 1.0, 1.0), cv2.LINE_8, _SHIFT)

    if spec.lighting_gradient > 0 or spec.vignette > 0:
        yy = np.arange(h_img, dtype=np.float32)[:, None] - np.float32((h_img - 1) / 2)
        xx = np.arange(w_img, dtype=np.float32)[None, :] - np.float32((w_img - 1) / 2)
        ca, sa = math.cos(look.light_angle), math.sin(look.light_angle)
        g = spec.lighting_gradient / (abs(w_img * ca) + abs(h_img * sa))
        light = 1.0 + (xx * np.float32(g * ca) + yy * np.float32(g * sa))
        if spec.vignette > 0:
            r2 = (xx * xx + yy * yy) * np.float32(1.0 / ((w_img / 2) ** 2 + (h_img / 2) ** 2))
            light *= 1.0 - np.float32(spec.vignette) * r2
        lum *= light
    if spec.blur_sigma > 0:
        lum = cv2.GaussianBlur(lum, (0, 0), spec.blur_sigma)
    channels = []
    for c, gain in enumerate(look.white_balance):  # saturating, rounding conversion to uint8
        lum_c = lum if tint is None else lum * tint[..., c]
        if spec.noise_sigma > 0:
            noise = _gaussian_noise(rng, lum.shape)
            channels.append(
                cv2.addWeighted(lum_c, gain, noise, spec.noise_sigma, 0.0, dtype=cv2.CV_8U)
            )
        else:
            channels.append(cv2.convertScaleAbs(np.maximum(lum_c, 0), alpha=gain))
    return cv2.merge(channels)


# ---------------------------------------------------------------------------------------------
# Ground truth and public entry points
# ---------------------------------------------------------------------------------------------


def _ground_truth(
    spec: SceneSpec, seed: int, paths: list[np.ndarray], hubs: list[list[int]], made: int
) -> dict:
    """The CONTRACTS.md §2 record of a scene (paths already resampled and rounded)."""
    crossings, tangential, points = count_crossings(paths, cable_width_px=spec.cable_width_px)
    cables = [
        {
            "id": k,
            "path": p.tolist(),
            "connectors": [p[0].tolist(), p[-1].tolist()],
            "length_px": float(_arc_length(p)[-1]),
        }
        for k, p in enumerate(paths)
    ]
    return {
        "width": int(spec.width),
        "height": int(spec.height),
        "px_per_cm": float(spec.px_per_cm),
        "cable_width_px": float(spec.cable_width_px),
        "cables": cables,
        "hubs": [[int(v) for v in box] for box in hubs],
        "objects": [],
        "crossings": int(crossings),
        "tangential_crossings": int(tangential),
        "tangential_made": int(made),
        "crossing_points": points,
        "tier": int(spec.tier),
        "seed": int(seed),
    }


def _gt_path(poly: np.ndarray) -> np.ndarray:
    """A centreline resampled <= 2 px apart and rounded to 0.01 px."""
    return np.round(_resample(poly, PATH_STEP_PX), 2)


def _backdrop(spec: SceneSpec, look: _Look, seed: int) -> Backdrop | None:
    """The spec's backdrop, from a generator of its own (None for a plain table)."""
    if spec.backdrop == "plain":
        return None
    rng = np.random.default_rng([seed, 0xBAC])
    level = 0.5 * (look.cable_centre + look.cable_edge)
    bd = cluttered_backdrop(rng, spec.height, spec.width, look.table, spec.cable_width_px, level)
    if spec.texture_strength > 0:
        tex = _texture(rng, spec.height, spec.width)
        return Backdrop(lum=bd.lum + np.float32(spec.texture_strength) * tex, tint=bd.tint)
    return bd


def render_scene(spec: SceneSpec, seed: int) -> RenderedScene:
    """Render a random scene; all randomness comes from ``np.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    layout = _layout(spec, rng)
    dense, made = _generate_cables(spec, layout, rng)
    paths = [_gt_path(p) for p in dense]
    out, back = np.array([1.0, 0.0]), np.array([-1.0, 0.0])
    size = (layout.plug_length, layout.plug_width)
    plugs = [
        c
        for p in paths
        for c in (_plug_corners(p[0], out, *size), _plug_corners(p[-1], back, *size))
    ]
    look = _sample_look(spec, rng)
    image = _draw(spec, look, rng, paths, layout.hubs, plugs, _backdrop(spec, look, seed))
    gt = _ground_truth(spec, seed, paths, [list(b) for b in layout.hubs], made)
    logger.debug(
        "scene %d: %d crossings, %d tangential", seed, gt["crossings"], gt["tangential_crossings"]
    )
    return RenderedScene(image=image, ground_truth=gt)


def render_paths(
    paths: list[np.ndarray],
    spec: SceneSpec,
    seed: int = 0,
    hubs: list[tuple[float, float, float, float]] | None = None,
) -> RenderedScene:
    """Render hand-made centrelines (each (N, 2) of [x, y]; later ones on top).

    With ``hubs`` (boxes [x0, y0, x1, y1]) the hubs are drawn and a plug covers each cable
    end, aligned with the cable's first/last few pixels; without, only the cables are drawn.
    ``seed`` drives the look (grey levels, light, noise). The ground truth's connectors are
    the path ends; ``spec.n_cables`` and the targets are ignored.
    """
    rng = np.random.default_rng(seed)
    gt_paths = []
    for k, p in enumerate(paths):
        arr = np.asarray(p, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
            raise SceneError(f"path {k} must be a finite (N, 2) array of [x, y] points")
        arr = _drop_repeats(arr)
        if len(arr) < 2:
            raise SceneError(f"path {k} needs at least 2 distinct points")
        gt_paths.append(_gt_path(arr))
    hub_boxes = [tuple(round(float(v)) for v in box) for box in hubs] if hubs else []
    if any(len(b) != 4 or b[2] <= b[0] or b[3] <= b[1] for b in hub_boxes):
        raise SceneError("every hub must be a box [x0, y0, x1, y1] with x1 > x0 and y1 > y0")
    plugs = []
    if hub_boxes:
        size = _plug_size(spec)
        for p in gt_paths:
            k = min(len(p) - 1, 8)
            plugs.append(_plug_corners(p[0], p[k] - p[0], *size))
            plugs.append(_plug_corners(p[-1], p[-1 - k] - p[-1], *size))
    look = _sample_look(spec, rng)
    image = _draw(spec, look, rng, gt_paths, hub_boxes, plugs, _backdrop(spec, look, seed))
    gt = _ground_truth(spec, seed, gt_paths, [list(b) for b in hub_boxes], 0)
    return RenderedScene(image=image, ground_truth=gt)


def cable_mask(ground_truth: dict) -> np.ndarray:
    """The pixels a scene's cables and their plugs cover (uint8, 1 = cable), from its ground
    truth (CONTRACTS.md §2): the label the learned segmenter is trained on. Plugs count as
    cable, since tracing starts at them; they are drawn at this generator's plug size."""
    mask = np.zeros((int(ground_truth["height"]), int(ground_truth["width"])), np.uint8)
    width = float(ground_truth["cable_width_px"])
    ppcm = float(ground_truth["px_per_cm"])
    size = PLUG_LENGTH_CM * ppcm, max(PLUG_WIDTH_CM * ppcm, 1.6 * width)
    for cable in ground_truth["cables"]:
        p = np.asarray(cable["path"], dtype=float)
        cv2.polylines(mask, [_fixed(p)], False, 1, max(1, round(width)), cv2.LINE_8, _SHIFT)
        if ground_truth["hubs"] and len(p) >= 2:
            k = min(len(p) - 1, 8)
            for tip, ahead in ((p[0], p[k]), (p[-1], p[-1 - k])):
                cv2.fillConvexPoly(mask, _fixed(_plug_corners(tip, ahead - tip, *size)), 1)
    return mask
