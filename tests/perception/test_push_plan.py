"""Divergence Push plans on generated crossings: the start is clear and inside the wedge, the
gripper comes within d_safe of a cable only in one stretch around d, the path stays in the
picture, and where no safe push exists the answer is a NoPlan with a reason.

Clearances are checked against an independent exact distance transform of the mask (scipy),
not against the planner's own."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import ndimage

from app.perception.cable_distance import NoPlan, cable_distance
from app.perception.divergence import DivergenceKind, DivergencePoint
from app.perception.motion_plans import plan_for
from app.perception.push_plan import PushPlan, plan_push, valid_end
from app.perception.segmentation import segment_cables
from app.perception.types import StopReason, Trace
from app.scenes.synthetic import render_paths
from tests.perception.conftest import spec


def _line(c: np.ndarray, angle: float, half: float) -> np.ndarray:
    t = np.linspace(-half, half, 700)
    return c + t[:, None] * np.array([np.cos(angle), np.sin(angle)])


def _trace(path: np.ndarray) -> Trace:
    return Trace(start_connector=0, path=path, stop=StopReason.CONNECTOR, end_connector=1)


@dataclasses.dataclass
class _Scene:
    seg: object
    cdt: object
    width: float  # measured cable width, image px
    size: tuple[int, int]


def _scene(paths, w: int, h: int, cw: float, cfg, seed: int, **look) -> _Scene:
    image = render_paths(paths, spec(w, h, cw, **look), seed=seed).image
    seg = segment_cables(image, cfg.segmentation)
    return _Scene(seg, cable_distance(seg, (w, h)), seg.cable_width_px, (w, h))


def _clearance(seg, pts: np.ndarray) -> np.ndarray:
    """Independent D_c (image px) at points (N, 2): exact EDT of the mask, bilinear."""
    exact = ndimage.distance_transform_edt(seg.mask == 0) / seg.scale
    q = seg.to_work(pts)
    return ndimage.map_coordinates(exact, [q[:, 1], q[:, 0]], order=1, mode="nearest")


def _assert_guarantees(plan: PushPlan, sc: _Scene, d: np.ndarray, cfg) -> np.ndarray:
    """The push guarantee, checked independently; returns the path's clearance."""
    d_safe = cfg.plans.gripper_clearance_widths * sc.width
    radius = cfg.plans.push_search_radius_widths * sc.width
    path = plan.path
    clear = _clearance(sc.seg, path)
    np.testing.assert_allclose(path[plan.through_index], d, atol=1e-6)
    np.testing.assert_allclose(path[0], plan.start_xy)
    np.testing.assert_allclose(path[-1], plan.end_xy)
    assert plan.gripper_clearance_px == pytest.approx(d_safe)
    # The start: on the table, clear of every cable by d_safe, within the search radius.
    assert clear[0] >= d_safe, (clear[0], d_safe)
    assert np.linalg.norm(path[0] - d) <= radius + 1.0
    # The path is dense and stays inside the picture.
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= 1.0 / sc.seg.scale + 1e-6
    w, h = sc.size
    assert (path >= 0).all() and (path[:, 0] <= w - 1).all() and (path[:, 1] <= h - 1).all()
    # Every point closer than d_safe to a cable lies in the one contact stretch, which holds d
    # and is the dip around it (no clear point inside it).
    near = np.flatnonzero(clear < d_safe)
    if plan.contact is None:
        assert not len(near)
    else:
        c0, c1 = plan.contact
        assert c0 <= plan.through_index <= c1
        if len(near):
            assert c0 <= near.min() and near.max() <= c1
        assert (clear[c0 : c1 + 1] < d_safe + 1.0 / sc.seg.scale).all()
        outside = np.r_[clear[:c0], clear[c1 + 1 :]]
        assert (outside >= d_safe).all()
    assert plan.min_clearance_px >= d_safe and plan.start_clearance_px >= d_safe
    assert np.hypot(*plan.direction) == pytest.approx(1.0)
    assert plan.angle_rad == pytest.approx(np.arctan2(plan.direction[1], plan.direction[0]))
    assert plan.departure_length_px <= plan.approach_length_px + 1.0
    return clear


def _angle_between(u: np.ndarray, v: np.ndarray) -> float:
    """Angle between two lines (directions up to sign), degrees."""
    c = abs(float(np.dot(u, v))) / (np.linalg.norm(u) * np.linalg.norm(v))
    return float(np.degrees(np.arccos(min(1.0, c))))


# (image width, height, drawn cable width, crossing angle, where d is, polarity, noise, seed)
CROSSINGS = [
    (960, 540, 5.0, 8, "center", "light_on_dark", 2.0, 1),
    (960, 540, 5.0, 12, "end", "dark_on_light", 2.0, 2),
    (960, 540, 5.0, 18, "center", "dark_on_light", 6.0, 3),
    (960, 540, 5.0, 25, "end", "light_on_dark", 2.0, 4),
    (960, 540, 9.0, 8, "end", "light_on_dark", 2.0, 5),
    (960, 540, 9.0, 10, "center", "dark_on_light", 2.0, 6),
    (960, 540, 9.0, 12, "center", "light_on_dark", 8.0, 7),
    (960, 540, 9.0, 15, "end", "dark_on_light", 2.0, 8),
    (960, 540, 9.0, 18, "end", "light_on_dark", 4.0, 9),
    (960, 540, 9.0, 22, "center", "light_on_dark", 2.0, 10),
    (960, 540, 9.0, 25, "center", "dark_on_light", 2.0, 11),
    (1280, 720, 14.0, 10, "end", "light_on_dark", 2.0, 12),
    (1280, 720, 14.0, 12, "center", "dark_on_light", 3.0, 13),
    (1280, 720, 14.0, 18, "center", "light_on_dark", 2.0, 14),
    (1280, 720, 14.0, 25, "end", "dark_on_light", 6.0, 15),
    (1920, 1080, 9.0, 8, "center", "dark_on_light", 2.0, 16),
    (1920, 1080, 9.0, 12, "end", "light_on_dark", 2.0, 17),
    (1920, 1080, 9.0, 16, "center", "light_on_dark", 5.0, 18),
    (1920, 1080, 9.0, 20, "end", "dark_on_light", 2.0, 19),
    (1920, 1080, 9.0, 25, "center", "light_on_dark", 2.0, 20),
    (640, 480, 4.0, 14, "center", "light_on_dark", 3.0, 21),
    (640, 480, 4.0, 20, "end", "dark_on_light", 2.0, 22),
]


@pytest.mark.parametrize(
    ("w", "h", "cw", "angle", "where", "polarity", "noise", "seed"),
    CROSSINGS,
    ids=[f"{c[0]}x{c[1]}-w{c[2]:g}-{c[3]}deg-{c[4]}-{c[5][:4]}-s{c[7]}" for c in CROSSINGS],
)
def test_push_through_a_shallow_crossing_keeps_the_guarantee(
    cfg, w, h, cw, angle, where, polarity, noise, seed
):
    rng = np.random.default_rng(seed)
    rot = np.radians(rng.uniform(-15.0, 15.0))
    c = np.array([w / 2, h / 2]) + rng.uniform(-20.0, 20.0, 2)
    a1, a2 = rot + np.radians(angle / 2), rot - np.radians(angle / 2)
    p1, p2 = _line(c, a1, 0.46 * w), _line(c, a2, 0.46 * w)
    sc = _scene([p1, p2], w, h, cw, cfg, seed, polarity=polarity, noise_sigma=noise)
    # d where the two cables cross, or where they go apart (as the tracer reports it): on the
    # first cable where the two centrelines are a measured width apart.
    u1 = np.array([np.cos(a1), np.sin(a1)])
    d = c if where == "center" else c + sc.width / (2 * np.sin(np.radians(angle / 2))) * u1
    point = DivergencePoint(xy=tuple(d), kind=DivergenceKind.TANGENTIAL, density=2, traces=(0, 1))
    plan = plan_for(point, [_trace(p1), _trace(p2)], sc.cdt, sc.width, cfg.plans)
    assert isinstance(plan, PushPlan), plan
    _assert_guarantees(plan, sc, d, cfg)
    # Straight cables: the start lies inside the narrow wedge they make (seen from the
    # crossing, between the two cables' directions), and the push runs along the wedge.
    bisector = np.array([np.cos(rot), np.sin(rot)])
    assert _angle_between(np.asarray(plan.start_xy) - c, bisector) < angle / 2
    assert _angle_between(np.asarray(plan.direction), bisector) < angle / 2
    # Clean straight cables leave room for the whole push: as far beyond d as before it.
    assert not plan.shortened
    assert plan.departure_length_px == pytest.approx(plan.approach_length_px, abs=1.0)


@pytest.mark.parametrize("angle", [60, 90])
def test_a_steep_crossing_gets_a_safe_push_or_an_honest_refusal(cfg, angle):
    w, h, cw = 960, 540, 9.0
    c = np.array([w / 2, h / 2])
    p1, p2 = _line(c, np.radians(angle / 2), 240), _line(c, -np.radians(angle / 2), 240)
    sc = _scene([p1, p2], w, h, cw, cfg, seed=angle)
    plan = plan_push(tuple(c), p1, p2, sc.cdt, sc.width, cfg.plans)
    if isinstance(plan, NoPlan):
        assert plan.reason and "\n" not in plan.reason
        return
    _assert_guarantees(plan, sc, c, cfg)


def test_a_cable_across_the_far_wedge_stops_the_push_short_of_it(cfg):
    """A third cable lies across the path beyond d: the push may not run into it."""
    w, h, cw = 960, 540, 9.0
    c = np.array([w / 2, h / 2])
    a = np.radians(6.0)
    p1, p2 = _line(c, a, 440), _line(c, -a, 440)
    third = np.stack([np.full(200, 700.0), np.linspace(20, h - 20, 200)], axis=1)
    sc = _scene([p1, p2, third], w, h, cw, cfg, seed=3)
    plan = plan_push(tuple(c), p1, p2, sc.cdt, sc.width, cfg.plans)
    assert isinstance(plan, PushPlan), plan
    _assert_guarantees(plan, sc, c, cfg)
    # The gripper (its centre) stays more than a cable width from the third cable's edge.
    gap = np.abs(plan.path[:, 0] - 700.0).min() - sc.width / 2
    assert gap > sc.width


@pytest.mark.parametrize(("angle", "bend"), [(12, 0.0015), (15, 0.0015), (15, 0.002), (20, 0.0025)])
def test_a_bent_wedge_is_followed_along_its_ridge(cfg, angle, bend):
    """Two cables crossing at a shallow angle that bend away together: a straight line from a
    clear ridge point to d would run over the inner cable, so the push follows the ridge."""
    w, h, cw, x0 = 960, 540, 9.0, 600.0
    x = np.linspace(40, w - 40, 600)
    pa = np.stack([x, h / 2 + bend * (x - x0) ** 2], axis=1)
    slope = np.tan(np.radians(angle))
    pb = np.stack([x, h / 2 + bend * (x - x0) ** 2 + slope * (x - x0)], axis=1)
    sc = _scene([pa, pb], w, h, cw, cfg, seed=5)
    d = np.array([x0, h / 2])
    plan = plan_push(tuple(d), pa, pb, sc.cdt, sc.width, cfg.plans)
    assert isinstance(plan, PushPlan), plan
    clear = _assert_guarantees(plan, sc, d, cfg)
    assert plan.follows_ridge
    # Away from the crossing the gripper never rides on a cable.
    approach = slice(0, plan.through_index + 1)
    far = np.linalg.norm(plan.path[approach] - d, axis=1) > 12 * sc.width
    assert (clear[approach][far] >= 0.25 * sc.width).all()


@pytest.mark.parametrize(("angle", "share"), [(10, 0.3), (14, 0.5), (20, 0.1)])
def test_a_shorter_push_goes_that_share_of_its_approach_beyond_d(cfg, angle, share):
    """``push_beyond_share`` below 1: the same start and approach, the part beyond d that share
    of the approach's length, with the same guarantee."""
    w, h, cw = 960, 540, 9.0
    c = np.array([w / 2, h / 2])
    a = np.radians(angle / 2)
    p1, p2 = _line(c, a, 0.46 * w), _line(c, -a, 0.46 * w)
    sc = _scene([p1, p2], w, h, cw, cfg, seed=angle)
    full = plan_push(tuple(c), p1, p2, sc.cdt, sc.width, cfg.plans)
    short_cfg = dataclasses.replace(cfg.plans, push_beyond_share=share)
    short = plan_push(tuple(c), p1, p2, sc.cdt, sc.width, short_cfg)
    assert isinstance(full, PushPlan) and isinstance(short, PushPlan), (full, short)
    _assert_guarantees(short, sc, c, cfg)
    np.testing.assert_allclose(short.start_xy, full.start_xy)
    assert short.approach_length_px == pytest.approx(full.approach_length_px)
    assert not short.shortened and short.beyond_share == share
    assert short.departure_length_px == pytest.approx(share * short.approach_length_px, abs=1.0)
    assert short.length_px < full.length_px


def _two_cables(cfg, w=960, h=540, cw=9.0, angle=14.0):
    c = np.array([w / 2, h / 2])
    a = np.radians(angle / 2)
    p1, p2 = _line(c, a, 0.46 * w), _line(c, -a, 0.46 * w)
    return c, p1, p2, _scene([p1, p2], w, h, cw, cfg, seed=1)


def test_no_cable_no_push(cfg):
    w, h = 640, 480
    seg = segment_cables(np.full((h, w, 3), 120, np.uint8), cfg.segmentation)
    cdt = cable_distance(seg, (w, h))
    p = _line(np.array([w / 2, h / 2]), 0.0, 200)
    plan = plan_push((w / 2, h / 2), p, p[::-1], cdt, seg.cable_width_px, cfg.plans)
    assert isinstance(plan, NoPlan) and "no cable" in plan.reason


@pytest.mark.parametrize("xy", [(2.0, 2.0), (959.0, 539.0), (-30.0, 100.0), (480.0, 5.0)])
def test_a_point_at_the_image_border_gets_no_push(cfg, xy):
    _, p1, p2, sc = _two_cables(cfg)
    plan = plan_push(xy, p1, p2, sc.cdt, sc.width, cfg.plans)
    assert isinstance(plan, NoPlan) and "border" in plan.reason
    assert plan.xy == pytest.approx(xy)


def test_no_clear_ridge_within_reach_is_refused_with_the_reason(cfg):
    c, p1, p2, sc = _two_cables(cfg)
    near = dataclasses.replace(cfg.plans, push_search_radius_widths=4.0)
    plan = plan_push(tuple(c), p1, p2, sc.cdt, sc.width, near)
    assert isinstance(plan, NoPlan) and "ridge" in plan.reason and "\n" not in plan.reason


def test_a_trace_without_length_gets_no_push(cfg):
    c, p1, _, sc = _two_cables(cfg)
    plan = plan_push(tuple(c), p1, np.array([c, c]), sc.cdt, sc.width, cfg.plans)
    assert isinstance(plan, NoPlan) and "tangent" in plan.reason


def test_plan_for_refuses_a_point_naming_unknown_traces(cfg):
    c, p1, p2, sc = _two_cables(cfg)
    point = DivergencePoint(xy=tuple(c), kind=DivergenceKind.TANGENTIAL, density=2, traces=(0, 5))
    plan = plan_for(point, [_trace(p1), _trace(p2)], sc.cdt, sc.width, cfg.plans)
    assert isinstance(plan, NoPlan) and "traces" in plan.reason


def test_plan_for_sends_a_tangential_point_to_the_push(cfg):
    c, p1, p2, sc = _two_cables(cfg)
    point = DivergencePoint(xy=tuple(c), kind=DivergenceKind.TANGENTIAL, density=2, traces=(1, 0))
    plan = plan_for(point, [_trace(p1), _trace(p2)], sc.cdt, sc.width, cfg.plans)
    assert isinstance(plan, PushPlan)
    assert plan.through_xy == pytest.approx(tuple(c))


# ---------------------------------------------------------------------------------------------
# The guarantee check itself, on hand-made clearance profiles (d at index 5, clear at >= 10)
# ---------------------------------------------------------------------------------------------


def _end(profile, allowed=None, through=5):
    clearance = np.asarray(profile, dtype=float)
    ok = np.ones(len(clearance), bool) if allowed is None else np.asarray(allowed)
    return valid_end(clearance, ok, through, clear_px=10.0, tol=1.0)


def test_a_single_dip_around_d_is_valid_to_the_end():
    assert _end([12, 11, 8, 5, 2, 0, 2, 5, 8, 11, 12]) == 10


def test_a_start_within_d_safe_is_refused():
    assert _end([9, 11, 8, 5, 2, 0, 2, 5, 8, 11, 12]) is None


def test_a_second_dip_before_d_is_refused():
    assert _end([12, 5, 12, 5, 2, 0, 2, 5, 8, 11, 12]) is None


def test_a_cable_met_on_the_way_to_d_is_refused():
    # Below d_safe all along, but the clearance falls again going out from d: another cable.
    assert _end([12, 9, 3, 8, 6, 0, 2, 5, 8, 11, 12]) is None


def test_a_point_outside_the_image_is_refused():
    allowed = [True, False] + [True] * 9
    assert _end([12, 11, 8, 5, 2, 0, 2, 5, 8, 11, 12], allowed) is None


def test_beyond_d_the_path_stops_before_it_meets_a_cable_again():
    # Clear again at index 9, then back within d_safe at 11: the path ends at 10.
    assert _end([12, 11, 8, 5, 2, 0, 2, 5, 8, 11, 12, 6, 3]) == 10
    # A cable coming at the gripper inside the contact stretch: stop at the highest point.
    assert _end([12, 11, 8, 5, 2, 0, 2, 5, 7, 4, 1, 0]) == 8
    # The picture's edge.
    allowed = [True] * 9 + [False] * 2
    assert _end([12, 11, 8, 5, 2, 0, 2, 5, 8, 11, 12], allowed) == 8
