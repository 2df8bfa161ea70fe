"""Divergence Push (METHOD.md step 8) for a tangential divergence point d, in image pixels.

Two cables cross at a shallow angle at d. Their tangent lines there (fitted to the two traces
over about two cable widths of arc either side of the traces' points nearest d) make a narrow
double wedge. The push starts on the ridge set R of the Cable Distance Transform, inside the
wedge the two cables make on one side of d, at least d_safe (the gripper's width) from every
cable and within the search radius. "Inside the wedge" is between the two tangent lines or,
where the cables bend away from their tangents before the wedge is wide enough for the
gripper, between the traced cables themselves (the region the two traces enclose on that side
of d). The gripper slides from the start through d and on by the same distance beyond d
(the paper's push; ``push_beyond_share`` of it when configured shorter), along the push
direction, so that the two cables are spread apart.

The approach is a straight line when it can be. When the straight line would pass within
d_safe of a cable away from d, or run over one cable alone, the approach follows the ridge
instead: a least-cost route from the start to d whose cost falls with the clearance, so that
it keeps to the ridge (and, nearer d, to the middle of the wedge); it stays inside the wedge
and touches a cable only where the two lie on each other. The part beyond d is straight along
the push direction; when that line would have to stop short, it is tried along the wedge's
axis, aimed at the ridge beyond d, and following that ridge in the same way.

Every plan is checked on its dense path before it is returned: the path stays inside the
image; the start is clear; all points closer than d_safe to a cable form one stretch that
contains d (the contact stretch, where the gripper pushes the cables, which is unavoidable);
going outward from d along that stretch the clearance only rises (no other cable comes at the
gripper); and the gripper touches a cable only where the two crossing cables lie together.
Beyond d the path is cut short where it would break this, and kept if it still reaches half
the approach's length. Both sides of d are tried; full-length plans win over shortened ones,
then the shorter. When no start passes, the result is a
:class:`~app.perception.cable_distance.NoPlan` with the reason.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import cv2
import numpy as np
from skimage.graph import MCP_Geometric

from app.config import PlanConfig
from app.perception.cable_distance import CableDistance, NoPlan
from app.perception.flag_runs import true_runs

logger = logging.getLogger(__name__)

# Tangents are fitted over this many cable widths of arc either side of the nearest point.
_TANGENT_HALF_ARC_WIDTHS = 2.0
# Start candidates: the clearest ridge point in each ring of this width around d.
_RING_WIDTHS = 1.0
# Ridge-following pushes are tried from at most this many starts per side, and a
# ridge-following part beyond d towards at most this many ends.
_MAX_ROUTED_STARTS = 4
_MAX_DEPARTURE_TARGETS = 2
# Sub-pixel bits for OpenCV's drawing.
_SHIFT = 4
# Dense paths are checked every this many working pixels.
_CHECK_STEP_WORK = 0.5
# Going outward from d, the clearance in the contact stretch may fall back this much (mask
# edges are ragged) before it counts as a cable coming at the gripper.
_DIP_TOLERANCE_WIDTHS = 0.5
# A path point this close to a cable touches it (in cable widths). It may do so only where
# both crossing cables pass within the second distance (where they lie on each other), or in
# the crossing's lens: where the two cables, crossing at the angle of their tangents, are too
# close together for the gripper to pass between them.
_TOUCH_WIDTHS = 0.25
_TOGETHER_WIDTHS = 1.0
# The push direction is that of the approach over its last this many cable widths.
_DIRECTION_WIDTHS = 2.0
# When the part beyond d must be cut short, it keeps at least this share of its planned length.
_MIN_DEPARTURE_SHARE = 0.5


@dataclass(frozen=True)
class PushPlan:
    """A Divergence Push in image pixels: start -> d -> end.

    ``path`` is dense (points at most about one pixel apart) so that its clearance can be
    checked point by point. ``contact`` is the inclusive index range of the path points closer
    than d_safe to a cable: one stretch holding ``through_index`` (None when d itself is clear).
    """

    through_xy: tuple[float, float]  # the divergence point d
    start_xy: tuple[float, float]  # where the gripper goes down, on a ridge
    end_xy: tuple[float, float]  # where the push ends: the approach's length beyond d
    direction: tuple[float, float]  # unit direction of the push leaving d (image axes, y down)
    angle_rad: float  # atan2 of ``direction``
    path: np.ndarray  # (N, 2) float, image pixels
    through_index: int  # path[through_index] is d
    contact: tuple[int, int] | None
    start_clearance_px: float  # D_c at the start
    min_clearance_px: float  # smallest D_c along the path outside the contact stretch
    gripper_clearance_px: float  # d_safe this plan keeps
    approach_length_px: float  # path length from the start to d
    departure_length_px: float  # from d to the end: the approach's length unless cut short
    follows_ridge: bool  # part of the path follows the ridge instead of a straight line
    # the part beyond d was planned this share of the approach's length (1: the same distance)
    beyond_share: float = 1.0

    @property
    def length_px(self) -> float:
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())

    @property
    def shortened(self) -> bool:
        """The part beyond d stops short of its planned length, ``beyond_share`` of the
        approach's (a cable or the image border is in the way)."""
        return self.departure_length_px < self.beyond_share * self.approach_length_px - 1.0


@dataclass(frozen=True)
class _Line:
    """A cable's tangent line at d: through ``point`` along the unit vector ``direction``."""

    point: np.ndarray
    direction: np.ndarray


def tangent_line(path: np.ndarray, xy: np.ndarray, half_arc_px: float) -> _Line | None:
    """The tangent of ``path`` (N, 2) at its point nearest ``xy``: the principal direction of
    the points within ``half_arc_px`` of arc either side, oriented along the path. None when
    the path has no length there."""
    path = np.asarray(path, dtype=np.float64)
    if len(path) < 2:
        return None
    k = int(np.argmin(np.linalg.norm(path - xy, axis=1)))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    near = np.abs(arc - arc[k]) <= half_arc_px
    near[max(0, k - 1) : k + 2] = True
    pts = path[near]
    chord = pts[-1] - pts[0]
    if np.linalg.norm(chord) < 1e-9:
        return None
    _, _, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
    t = vt[0] if np.dot(vt[0], chord) >= 0 else -vt[0]
    return _Line(point=path[k], direction=t / np.linalg.norm(t))


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


@dataclass(frozen=True)
class _Cable:
    """The part of one trace near d (ordered along the trace), the index of its point
    nearest d, and its tangent line there."""

    points: np.ndarray
    split: int
    line: _Line


def local_cable(
    path: np.ndarray, xy: np.ndarray, width_px: float, reach_px: float
) -> _Cable | None:
    """The part of ``path`` within ``reach_px`` of arc of its point nearest ``xy``, with its
    tangent line there; None when the trace has no length near ``xy``."""
    path = np.asarray(path, dtype=np.float64)
    if len(path) < 2:
        return None
    path = path[np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])]
    line = tangent_line(path, xy, _TANGENT_HALF_ARC_WIDTHS * width_px)
    if line is None:
        return None
    k = int(np.argmin(np.linalg.norm(path - xy, axis=1)))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    keep = np.flatnonzero(np.abs(arc - arc[k]) <= reach_px)
    return _Cable(points=path[keep], split=int(k - keep[0]), line=line)


class _Wedge:
    """The two crossing cables drawn on the search window's working grid: where the wedge
    between them is, and (on first use) where the two lie on each other.

    The wedge is the region between the two tangent lines at d, together with the region
    between the traced cables themselves on either side of d (each side closed by the
    segment between the two cables' ends)."""

    def __init__(self, a: _Cable, b: _Cable, cdt: CableDistance, box: tuple[int, int, int, int]):
        self.cdt, self.box = cdt, box
        x0, y0, x1, y1 = box
        self.shape = (y1 - y0, x1 - x0)
        pa, ka = a.points, a.split
        pb, kb = b.points, b.split
        if np.dot(a.line.direction, b.line.direction) < 0:
            pb, kb = pb[::-1], len(pb) - 1 - kb
        self._lines = (pa, pb)
        between = np.zeros(self.shape, np.uint8)
        for part_a, part_b in ((pa[ka:], pb[kb:]), (pa[: ka + 1], pb[: kb + 1])):
            polygon = self._fixed(np.vstack([part_a, part_b[::-1]]))
            cv2.fillPoly(between, [polygon], 1, lineType=cv2.LINE_8, shift=_SHIFT)
        gx = cdt.to_image(np.arange(x0, x1, dtype=np.float64))
        gy = cdt.to_image(np.arange(y0, y1, dtype=np.float64))
        tb = (
            b.line.direction
            if np.dot(a.line.direction, b.line.direction) >= 0
            else -b.line.direction
        )
        side_a = _outer_cross(a.line.direction, a.line.point, gx, gy)
        side_b = _outer_cross(tb, b.line.point, gx, gy)
        self.between = (between > 0) | (side_a * side_b < 0)
        self._together: np.ndarray | None = None

    def _fixed(self, points: np.ndarray) -> np.ndarray:
        """Image points as fixed-point window coordinates for OpenCV's drawing."""
        work = self.cdt.to_work(points) - self.box[:2]
        return np.rint(work * (1 << _SHIFT)).astype(np.int32)

    def together(self, reach_px: float) -> np.ndarray:
        """Window pixels within ``reach_px`` (image px) of both cables' centrelines: where
        the two cables lie on each other. Drawn on first use."""
        if self._together is None:
            thickness = max(1, int(round(2.0 * reach_px * self.cdt.scale)) + 1)
            drawn = []
            for line in self._lines:
                canvas = np.zeros(self.shape, np.uint8)
                cv2.polylines(canvas, [self._fixed(line)], False, 1, thickness, cv2.LINE_8, _SHIFT)
                drawn.append(canvas > 0)
            self._together = drawn[0] & drawn[1]
        return self._together

    def at(self, grid: np.ndarray, points: np.ndarray, outside: float | bool) -> np.ndarray:
        """``grid`` (a window array) at the pixels nearest ``points`` (N, 2, image px)."""
        c = np.rint(self.cdt.to_work(points)).astype(np.intp) - self.box[:2]
        ok = (c[:, 0] >= 0) & (c[:, 1] >= 0) & (c[:, 0] < self.shape[1]) & (c[:, 1] < self.shape[0])
        out = np.full(len(points), outside, dtype=grid.dtype)
        out[ok] = grid[c[ok, 1], c[ok, 0]]
        return out


def _outer_cross(t: np.ndarray, p: np.ndarray, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """cross(t, (x, y) - p) over the grid of columns ``gx`` and rows ``gy``."""
    return t[0] * (gy[:, None] - p[1]) - t[1] * (gx[None, :] - p[0])


def _densify(vertices: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along the polyline at most ``step`` apart, and the index of each vertex."""
    seg = np.linalg.norm(np.diff(vertices, axis=0), axis=1)
    n = np.maximum(1, np.ceil(seg / step).astype(int))
    index = np.concatenate([[0], np.cumsum(n)])
    k = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(index[-1]) - index[k]) / n[k]
    pts = vertices[k] + t[:, None] * (vertices[k + 1] - vertices[k])
    return np.vstack([pts, vertices[-1:]]), index


def _contact(low: np.ndarray) -> tuple[int, int]:
    """The inclusive [first, last] index range of the first run of ``low``."""
    first, stop = true_runs(low)[0]
    return first, stop - 1


def _rises(clearance: np.ndarray, tol: float) -> np.ndarray:
    """For a clearance profile read outward from d: is each point no lower (within ``tol``)
    than every point before it? A drop means a cable comes at the gripper."""
    return clearance >= np.maximum.accumulate(clearance) - tol


def valid_end(
    clearance: np.ndarray, allowed: np.ndarray, through: int, clear_px: float, tol: float
) -> int | None:
    """The last index up to which a dense push path keeps the guarantee, or None when the
    approach (indices up to ``through``, the point d) already breaks it.

    The guarantee: every point is ``allowed`` (in the image, and touching a cable only where
    the two crossing cables lie together); the start is clear; the points closer than
    ``clear_px`` to a cable form one stretch that holds d, and inside it the clearance only
    rises, within ``tol``, going outward from d (a dip around d: the cables at d, no other
    cable met on the way). Beyond d the path is cut before the first point that breaks it
    (where a cable comes at it: at the last highest clearance before that).
    """
    low = clearance < clear_px
    if not allowed[: through + 1].all() or low[0]:
        return None
    if low[through]:
        runs = true_runs(low[: through + 1])
        if len(runs) != 1:
            return None
        back = clearance[runs[0][0] : through + 1][::-1]
        if not _rises(back, tol).all():
            return None
    elif low[: through + 1].any():
        return None
    ahead, low_ahead = clearance[through:], low[through:]
    bad = ~allowed[through:]
    drop = np.zeros(len(ahead), bool)
    if low[through]:
        clear_at = int(np.argmax(~low_ahead)) if (~low_ahead).any() else len(ahead)
        in_contact = np.arange(len(ahead)) < clear_at
        drop = in_contact & ~_rises(ahead, tol)
        bad |= drop | (~in_contact & low_ahead)
    else:
        bad |= low_ahead
    if not bad.any():
        return len(clearance) - 1
    first = int(np.argmax(bad))
    if drop[first]:
        # A cable comes at the gripper: stop where the clearance was last at its highest.
        return through + first - 1 - int(np.argmax(ahead[:first][::-1]))
    return through + first - 1


@dataclass(frozen=True)
class _Routes:
    """Least-cost routes from d over the search window (working grid)."""

    mcp: MCP_Geometric
    cumulative: np.ndarray


class _PushSearch:
    """Everything one push plan needs, computed once: d, the cables, the thresholds, the
    start candidates and (lazily) the ridge-following routes."""

    def __init__(
        self,
        d: np.ndarray,
        cables: tuple[_Cable, _Cable],
        cdt: CableDistance,
        d_safe: float,
        radius: float,
        width_px: float,
        cfg: PlanConfig,
    ) -> None:
        self.d, self.cdt, self.d_safe, self.radius = d, cdt, d_safe, radius
        self.cables = cables
        # Half a working pixel of margin: the clearance is read from the working grid.
        self.clear_px = d_safe + 0.5 / cdt.scale
        self.width_px = width_px
        self.beyond_share = cfg.push_beyond_share
        a, b = cables[0].line, cables[1].line
        tb = b.direction if np.dot(a.direction, b.direction) >= 0 else -b.direction
        self.axis = (a.direction + tb) / np.linalg.norm(a.direction + tb)
        self.lens_px = _lens_reach(d, a, b, d_safe + width_px, radius)
        self.box = cdt.window(tuple(d), radius)
        self.wedge = _Wedge(*cables, cdt, self.box)
        ridge = cdt.ridge_mask(tuple(d), radius, cfg)
        pts = ridge.points()
        clearance = cdt.sample(pts) if len(pts) else np.zeros(0)
        ok = (
            (clearance >= self.clear_px)
            & (np.linalg.norm(pts - d, axis=1) <= radius)
            & (cdt.border_distance(pts) >= d_safe)
            & self.wedge.at(self.wedge.between, pts, outside=False)
        )
        self.starts, self.start_clearance = pts[ok], clearance[ok]
        self._candidates: dict[int, np.ndarray] = {}
        self._routes: _Routes | None = None

    def best(self) -> PushPlan | None:
        """The plan to use: straight pushes first, ridge-following ones when no straight push
        goes its full length; of those found, full before cut short, then the shortest."""
        plans = [p for p in (self._straight(+1), self._straight(-1)) if p is not None]
        if not any(not p.shortened for p in plans):
            plans += [p for p in (self._ridge(+1), self._ridge(-1)) if p is not None]
        return min(plans, key=lambda p: (p.shortened, p.length_px)) if plans else None

    def candidates(self, side: int) -> np.ndarray:
        """Indices into ``starts`` on one side of d: the clearest point of each ring around d,
        nearest ring first."""
        if side not in self._candidates:
            self._candidates[side] = self._rings(side)
        return self._candidates[side]

    def _rings(self, side: int) -> np.ndarray:
        rel = self.starts - self.d
        on_side = np.flatnonzero(side * (rel @ self.axis) > 0)
        if not len(on_side):
            return on_side
        ring = np.floor(np.linalg.norm(rel[on_side], axis=1) / (_RING_WIDTHS * self.width_px))
        order = np.lexsort((-self.start_clearance[on_side], ring))
        first = np.concatenate([[True], np.diff(ring[order]) > 0])
        return on_side[order[first]]

    def _straight(self, side: int) -> PushPlan | None:
        """The nearest start on ``side`` from which a straight push keeps the guarantee."""
        return _first_full(
            plan
            for k in self.candidates(side)
            for plan in self._pushes(np.vstack([self.starts[k], self.d]), side, routed=False)
        )

    def _ridge(self, side: int) -> PushPlan | None:
        """The nearest start on ``side`` from which a push keeps the guarantee when it follows
        the ridge before d, after d, or both."""
        return _first_full(self._ridge_plans(side))

    def _ridge_plans(self, side: int) -> Iterator[PushPlan | None]:
        """Pushes from the nearest starts on ``side``: a ridge-following approach with the
        straight parts beyond d, then either approach with a ridge-following part beyond."""
        for k in self.candidates(side)[:_MAX_ROUTED_STARTS]:
            straight = np.vstack([self.starts[k], self.d])
            for approach in (straight, self._route(self.starts[k], towards_d=True)):
                if approach is None:
                    continue
                routed = approach is not straight
                if routed:
                    yield from self._pushes(approach, side, routed=True)
                for target in self._targets(-side, self._beyond_px(approach)):
                    yield self.plan(approach, self._route(target, towards_d=False), routed=True)

    def _pushes(self, approach: np.ndarray, side: int, routed: bool) -> Iterator[PushPlan | None]:
        """Pushes along ``approach`` that go on straight beyond d: in the direction in which
        the approach arrives; when that one must stop short, along the wedge's axis, then
        aimed at the ridge on the far side of d."""
        first = self.plan(approach, None, routed=routed)
        yield first
        if (first is not None and not first.shortened) or not self._approach_ok(approach):
            return
        beyond = self._beyond_px(approach)
        yield self.plan(approach, np.vstack([self.d, self.d - side * beyond * self.axis]), routed)
        for target in self._targets(-side, beyond):
            yield self.plan(approach, np.vstack([self.d, target]), routed)

    def _beyond_px(self, approach: np.ndarray) -> float:
        """How far a push along ``approach`` (vertices from the start to d) is planned to go
        on beyond d: ``beyond_share`` of the approach's length."""
        return self.beyond_share * float(np.linalg.norm(np.diff(approach, axis=0), axis=1).sum())

    def _targets(self, side: int, length: float) -> list[np.ndarray]:
        """Ends for a ridge-following part beyond d on ``side``: ridge starts about ``length``
        from d, those at least that far first."""
        idx = self.candidates(side)
        dist = np.linalg.norm(self.starts[idx] - self.d, axis=1)
        order = np.lexsort((np.where(dist >= length, dist, -dist), dist < length))
        return [self.starts[k] for k in idx[order][:_MAX_DEPARTURE_TARGETS]]

    def plan(
        self, approach: np.ndarray, departure: np.ndarray | None, routed: bool
    ) -> PushPlan | None:
        """A push along ``approach`` (vertices from the start to d) and ``departure``
        (vertices from d on; None: straight on along the push direction), beyond d at most
        ``beyond_share`` of the approach's length; checked, and cut short beyond d where it
        must be. None when no valid push remains."""
        leg = np.linalg.norm(np.diff(approach, axis=0), axis=1)
        if leg[-1] < 1e-6 or (departure is not None and len(departure) < 2):
            return None
        length = float(leg.sum())
        beyond_px = self._beyond_px(approach)
        arrival = _direction(approach, _DIRECTION_WIDTHS * self.width_px)
        if arrival is None:
            return None
        beyond = approach[-1:] + beyond_px * arrival if departure is None else departure[1:]
        path, index = _densify(np.vstack([approach, beyond]), _CHECK_STEP_WORK / self.cdt.scale)
        through = int(index[len(approach) - 1])
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        path = path[arc <= arc[through] + beyond_px + 1e-6]
        clearance = self.cdt.sample(path)
        end = valid_end(
            clearance,
            self._allowed(path, clearance),
            through,
            self.clear_px,
            _DIP_TOLERANCE_WIDTHS * self.width_px,
        )
        if end is None:
            return None
        path, clearance = path[: end + 1], clearance[: end + 1]
        departure_px = float(arc[end] - arc[through])
        if departure_px < _MIN_DEPARTURE_SHARE * beyond_px:
            return None
        low = clearance < self.clear_px
        u = _direction(path[through:][::-1], _DIRECTION_WIDTHS * self.width_px)
        if u is None:
            return None
        u = -u
        return PushPlan(
            through_xy=(float(self.d[0]), float(self.d[1])),
            start_xy=(float(path[0, 0]), float(path[0, 1])),
            end_xy=(float(path[-1, 0]), float(path[-1, 1])),
            direction=(float(u[0]), float(u[1])),
            angle_rad=float(np.arctan2(u[1], u[0])),
            path=path,
            through_index=through,
            contact=_contact(low) if low[through] else None,
            start_clearance_px=float(clearance[0]),
            min_clearance_px=float(clearance[~low].min()),
            gripper_clearance_px=self.d_safe,
            approach_length_px=length,
            departure_length_px=departure_px,
            follows_ridge=routed,
            beyond_share=self.beyond_share,
        )

    def _approach_ok(self, approach: np.ndarray) -> bool:
        """Does the approach alone (vertices from the start to d) keep the guarantee?"""
        path, _ = _densify(approach, _CHECK_STEP_WORK / self.cdt.scale)
        clearance = self.cdt.sample(path)
        tol = _DIP_TOLERANCE_WIDTHS * self.width_px
        allowed = self._allowed(path, clearance)
        return valid_end(clearance, allowed, len(path) - 1, self.clear_px, tol) is not None

    def _allowed(self, path: np.ndarray, clearance: np.ndarray) -> np.ndarray:
        """For each path point: inside the image, and touching a cable only where both
        crossing cables pass close by (where they lie together)."""
        allowed = self.cdt.inside_image(path)
        touching = np.flatnonzero(allowed & (clearance < _TOUCH_WIDTHS * self.width_px))
        if len(touching):
            allowed[touching] = self._together(path[touching])
        return allowed

    def _together(self, points: np.ndarray) -> np.ndarray:
        """For each point (N, 2): is it on both crossing cables at once, or within the lens
        around d?"""
        together = self.wedge.together(_TOGETHER_WIDTHS * self.width_px)
        near_d = np.linalg.norm(points - self.d, axis=1) <= self.lens_px
        return self.wedge.at(together, points, outside=False) | near_d

    def _route(self, xy: np.ndarray, towards_d: bool) -> np.ndarray | None:
        """Vertices of the ridge-following path between the ridge point ``xy`` and d: the
        least-cost route over the window, smoothed. ``towards_d``: from ``xy`` to d; else
        from d to ``xy``."""
        routes = self._routing()
        x0, y0 = self.box[:2]
        cx, cy = np.rint(self.cdt.to_work(xy)).astype(int) - (x0, y0)
        if not np.isfinite(routes.cumulative[cy, cx]):
            return None
        chain = np.asarray(routes.mcp.traceback((cy, cx)), dtype=np.float64)[::-1]  # xy -> d
        route = self.cdt.to_image(chain[:-1, ::-1] + (x0, y0))
        if not len(route):
            return None
        vertices = np.vstack([_smooth(route, self.width_px * self.cdt.scale), self.d])
        return vertices if towards_d else vertices[::-1]

    def _routing(self) -> _Routes:
        """The least-cost routes from d, computed on first use. The cost falls with the
        clearance, so that a route keeps to the ridge, the clearest line; a route may not touch
        a cable except where the two crossing cables lie together."""
        if self._routes is not None:
            return self._routes
        x0, y0, x1, y1 = self.box
        dist = self.cdt.dist[y0:y1, x0:x1]
        gx = self.cdt.to_image(np.arange(x0, x1, dtype=np.float64))
        gy = self.cdt.to_image(np.arange(y0, y1, dtype=np.float64))
        w, h = self.cdt.image_size
        inside = ((gy >= 0) & (gy <= h - 1))[:, None] & ((gx >= 0) & (gx <= w - 1))[None, :]
        # Inside the wedge: off the cables, between them; on them, only where both lie
        # together. A route must not come to d from outside the wedge, nor run along one cable.
        together = self.wedge.together(_TOGETHER_WIDTHS * self.width_px)
        touching = dist < _TOUCH_WIDTHS * self.width_px
        passable = inside & np.where(touching, together, self.wedge.between)
        seed = np.rint(self.cdt.to_work(self.d)).astype(int) - (x0, y0)
        passable[seed[1], seed[0]] = True
        costs = np.where(passable, (self.width_px / (dist + 0.25 * self.width_px)) ** 2, np.inf)
        mcp = MCP_Geometric(costs, fully_connected=True)
        cumulative, _ = mcp.find_costs([(seed[1], seed[0])])
        self._routes = _Routes(mcp, cumulative)
        return self._routes


def _lens_reach(d: np.ndarray, a: _Line, b: _Line, gap_px: float, cap_px: float) -> float:
    """How far from d the crossing's lens reaches: the distance from d to where the tangent
    lines cross, plus the distance from there at which they are ``gap_px`` apart (beyond it
    the gripper fits between the cables); at most ``cap_px``."""
    sin_half = np.sqrt(max(0.0, 1.0 - abs(float(np.dot(a.direction, b.direction)))) / 2.0)
    det = _cross(a.direction, b.direction)
    if sin_half < 1e-3 or abs(det) < 1e-9:
        return cap_px
    s = _cross(b.point - a.point, b.direction) / det  # a.point + s * a.direction is on b
    crossing = a.point + s * a.direction
    return float(min(cap_px, np.linalg.norm(crossing - d) + 0.5 * gap_px / sin_half))


def _direction(approach: np.ndarray, over_px: float) -> np.ndarray | None:
    """Unit direction in which ``approach`` (vertices) arrives at its end, over its last
    ``over_px`` of arc (all of it when shorter); None when it has no length."""
    rest = np.concatenate(
        [[0.0], np.cumsum(np.linalg.norm(np.diff(approach[::-1], axis=0), axis=1))]
    )
    back = approach[::-1][min(int(np.searchsorted(rest, over_px)), len(approach) - 1)]
    v = approach[-1] - back
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else None


def _first_full(plans: Iterable[PushPlan | None]) -> PushPlan | None:
    """The first plan that is not cut short; else the first one; else None."""
    fallback = None
    for plan in plans:
        if plan is not None and not plan.shortened:
            return plan
        fallback = fallback or plan
    return fallback


def _smooth(route: np.ndarray, window_px: float) -> np.ndarray:
    """A pixel-step route smoothed by a moving average over ``window_px`` points, thinned to a
    point every half window; its two ends stay where they are."""
    k = max(1, int(round(window_px)))
    if len(route) <= 2 * k:
        return route
    kernel = np.ones(2 * k + 1) / (2 * k + 1)
    padded = np.pad(route, ((k, k), (0, 0)), mode="edge")
    smooth = np.stack([np.convolve(padded[:, i], kernel, mode="valid") for i in (0, 1)], axis=1)
    keep = np.unique(np.concatenate([np.arange(0, len(route), max(1, k // 2)), [len(route) - 1]]))
    out = smooth[keep]
    out[0], out[-1] = route[0], route[-1]
    return out


def plan_push(
    point_xy: tuple[float, float],
    path_a: np.ndarray,
    path_b: np.ndarray,
    cdt: CableDistance,
    width_px: float,
    cfg: PlanConfig,
) -> PushPlan | NoPlan:
    """The Divergence Push through ``point_xy`` between the cables traced by ``path_a`` and
    ``path_b`` ((N, 2) image pixels); ``width_px`` is the measured cable width. See the module
    docstring."""
    d = np.asarray(point_xy, dtype=np.float64)
    xy = (float(d[0]), float(d[1]))
    if cdt.is_empty or width_px <= 0.0:
        return NoPlan("no cable in the picture: nothing to push", xy)
    d_safe = cfg.gripper_clearance_widths * width_px
    if not cdt.inside_image(d)[0] or cdt.border_distance(d)[0] < d_safe:
        return NoPlan(
            f"the divergence point lies within d_safe = {d_safe:.0f} px of the image border", xy
        )
    radius = cfg.push_search_radius_widths * width_px
    a = local_cable(path_a, d, width_px, 2.0 * radius)
    b = local_cable(path_b, d, width_px, 2.0 * radius)
    if a is None or b is None:
        return NoPlan("a trace has no length near the divergence point: no tangent line", xy)
    search = _PushSearch(d, (a, b), cdt, d_safe, radius, width_px, cfg)
    if not len(search.starts):
        return NoPlan(
            f"no ridge point between the two cables lies {d_safe:.0f} px from every cable "
            f"within {radius:.0f} px of the divergence point",
            xy,
        )
    best = search.best()
    if best is not None:
        logger.debug(
            "push through (%.0f, %.0f): start (%.0f, %.0f), %.0f px, ridge %s, shortened %s",
            *xy,
            *best.start_xy,
            best.length_px,
            best.follows_ridge,
            best.shortened,
        )
        return best
    return NoPlan(
        f"every push from the {len(search.starts)} ridge start(s) would come within "
        f"{d_safe:.0f} px of a cable away from the divergence point, run over one cable, "
        f"or leave the image",
        xy,
    )
