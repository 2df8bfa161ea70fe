"""Cluster Dilation plans: the gripper goes down in the gap inside a cluster, clear of every
cable by tau_o (at least d_safe), inside the picture and near the cluster point; where there
is no such gap the answer is a NoPlan with a reason.

Clearances are checked against an independent exact distance transform of the mask (scipy)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import ndimage

from app.perception.cable_distance import NoPlan, cable_distance
from app.perception.dilation_plan import DilationPlan, plan_dilation
from app.perception.divergence import DivergenceKind, DivergencePoint
from app.perception.motion_plans import plan_for
from app.perception.segmentation import segment_cables
from app.scenes.synthetic import render_paths
from tests.perception.conftest import spec


def _cluster(w: int, h: int, cw: float, pocket: bool, tilt_deg: float = 5.0):
    """Four cables side by side, 2.5 drawn widths apart; with ``pocket`` the two upper and the
    two lower ones bow apart in the middle, leaving a lens-shaped gap between cables 1 and 2."""
    x = np.linspace(30, w - 30, 800)
    bow = np.exp(-(((x - w / 2) / (6 * cw)) ** 2)) * (5 * cw if pocket else 0.0)
    slope = np.tan(np.radians(tilt_deg))
    paths = []
    for k, offset in enumerate(np.array([-3.75, -1.25, 1.25, 3.75]) * cw):
        y = h / 2 + offset + (-bow if k < 2 else bow) + slope * (x - w / 2)
        paths.append(np.stack([x, y], axis=1))
    return paths


def _setup(paths, w, h, cw, cfg, seed=2, **look):
    image = render_paths(paths, spec(w, h, cw, **look), seed=seed).image
    seg = segment_cables(image, cfg.segmentation)
    return seg, cable_distance(seg, (w, h))


def _clearance(seg, xy) -> float:
    exact = ndimage.distance_transform_edt(seg.mask == 0) / seg.scale
    q = seg.to_work(np.asarray(xy, dtype=float))
    return float(ndimage.map_coordinates(exact, [[q[1]], [q[0]]], order=1)[0])


def _assert_guarantees(plan: DilationPlan, seg, d, size, cfg) -> None:
    width = seg.cable_width_px
    plans = cfg.plans
    tau_o = max(plans.dilation_open_widths, plans.gripper_clearance_widths) * width
    assert plan.open_threshold_px == pytest.approx(tau_o)
    assert tau_o >= plans.gripper_clearance_widths * width
    p = np.asarray(plan.point_xy)
    clear = _clearance(seg, p)
    assert clear >= tau_o and plan.clearance_px == pytest.approx(clear, abs=1e-3)
    w, h = size
    assert 0 <= p[0] <= w - 1 and 0 <= p[1] <= h - 1
    assert min(p[0], p[1], w - 1 - p[0], h - 1 - p[1]) >= tau_o  # the gripper's room is in view
    assert np.linalg.norm(p - d) == pytest.approx(plan.distance_px)
    assert plan.distance_px <= plans.dilation_search_radius_widths * width + 1e-6
    lo, hi = plans.dilation_min_area_widths2 * width**2, plans.dilation_max_area_widths2 * width**2
    assert lo <= plan.region_area_px2 <= hi


SIZES = [(960, 540, 9.0), (960, 540, 5.0), (1280, 720, 14.0), (1920, 1080, 9.0), (640, 480, 6.0)]


@pytest.mark.parametrize("polarity", ["light_on_dark", "dark_on_light"])
@pytest.mark.parametrize(("w", "h", "cw"), SIZES, ids=[f"{s[0]}x{s[1]}-w{s[2]:g}" for s in SIZES])
def test_the_gripper_goes_down_in_the_gap_inside_the_cluster(cfg, w, h, cw, polarity):
    paths = _cluster(w, h, cw, pocket=True)
    seg, cdt = _setup(paths, w, h, cw, cfg, polarity=polarity, noise_sigma=3.0)
    d = paths[1][400] + (3 * cw, 0.0)  # on the second cable, a little off the gap's middle
    point = DivergencePoint(xy=tuple(d), kind=DivergenceKind.CLUSTER, density=4, traces=(0, 1))
    plan = plan_for(point, [], cdt, seg.cable_width_px, cfg.plans)
    assert isinstance(plan, DilationPlan), plan
    _assert_guarantees(plan, seg, d, (w, h), cfg)
    # p* is in the gap: between the second and the third cable, where they have bowed apart.
    p = np.asarray(plan.point_xy)
    upper = np.interp(p[0], paths[1][:, 0], paths[1][:, 1])
    lower = np.interp(p[0], paths[2][:, 0], paths[2][:, 1])
    assert upper < p[1] < lower
    assert abs(p[0] - w / 2) < 6 * cw
    assert plan.center_xy == pytest.approx(tuple(d))


@pytest.mark.parametrize(("w", "h", "cw"), SIZES[:3])
def test_a_tight_bundle_without_a_gap_is_refused_not_sent_to_bare_table(cfg, w, h, cw):
    paths = _cluster(w, h, cw, pocket=False)
    seg, cdt = _setup(paths, w, h, cw, cfg)
    plan = plan_dilation(tuple(paths[1][400]), cdt, seg.cable_width_px, cfg.plans)
    assert isinstance(plan, NoPlan), plan
    assert "bare table" in plan.reason and "\n" not in plan.reason


def test_refusals_say_why(cfg):
    w, h, cw = 960, 540, 9.0
    paths = _cluster(w, h, cw, pocket=True)
    seg, cdt = _setup(paths, w, h, cw, cfg)
    d = tuple(paths[1][400])
    roomy = dataclasses.replace(cfg.plans, dilation_min_area_widths2=5000.0)
    plan = plan_dilation(d, cdt, seg.cable_width_px, roomy)
    assert isinstance(plan, NoPlan) and "too small" in plan.reason
    far = dataclasses.replace(cfg.plans, dilation_open_widths=20.0)
    plan = plan_dilation(d, cdt, seg.cable_width_px, far)
    assert isinstance(plan, NoPlan) and "from every cable" in plan.reason
    plan = plan_dilation((-10.0, 50.0), cdt, seg.cable_width_px, cfg.plans)
    assert isinstance(plan, NoPlan) and "outside the image" in plan.reason


def test_the_open_threshold_is_never_below_the_gripper_clearance(cfg):
    w, h, cw = 960, 540, 9.0
    paths = _cluster(w, h, cw, pocket=True)
    seg, cdt = _setup(paths, w, h, cw, cfg)
    low = dataclasses.replace(cfg.plans, dilation_open_widths=0.2)
    plan = plan_dilation(tuple(paths[1][400]), cdt, seg.cable_width_px, low)
    assert isinstance(plan, DilationPlan)
    assert plan.open_threshold_px == pytest.approx(
        cfg.plans.gripper_clearance_widths * seg.cable_width_px
    )
    assert _clearance(seg, plan.point_xy) >= plan.open_threshold_px


def test_no_cable_no_dilation(cfg):
    w, h = 640, 480
    seg = segment_cables(np.full((h, w, 3), 70, np.uint8), cfg.segmentation)
    cdt = cable_distance(seg, (w, h))
    plan = plan_dilation((w / 2, h / 2), cdt, seg.cable_width_px, cfg.plans)
    assert isinstance(plan, NoPlan) and "no cable" in plan.reason


@pytest.mark.parametrize("corner", [(0.0, 0.0), (959.0, 539.0)])
def test_a_cluster_point_at_the_image_corner_is_safe_or_refused(cfg, corner):
    w, h, cw = 960, 540, 9.0
    x = np.linspace(0, 200, 200)
    c = np.asarray(corner)
    sign = np.where(c > 0, -1.0, 1.0)
    paths = [
        np.stack([c[0] + sign[0] * x, c[1] + sign[1] * (x * f + 10 * k)], axis=1)
        for k, f in enumerate((0.3, 0.5, 0.8))
    ]
    seg, cdt = _setup([p.clip([0, 0], [w - 1, h - 1]) for p in paths], w, h, cw, cfg)
    plan = plan_dilation(tuple(c), cdt, seg.cable_width_px, cfg.plans)
    if isinstance(plan, NoPlan):
        assert plan.reason
    else:
        _assert_guarantees(plan, seg, c, (w, h), cfg)
