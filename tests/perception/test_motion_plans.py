"""The plans the pipeline makes for the divergence points of whole generated scenes (every tier,
both polarities, a wild one): every push starts clear of every cable and comes close to one only
in its one contact stretch around the point; every dilation point lies in open space with the
required clearance; no dilation point comes within the hub clearance of a hub or a connector's
plug, and no push within the gripper's width.
Clearances are measured with an independent exact distance transform, and the distance to the
hubs on their polygons and plug segments."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from scipy import ndimage

from app.perception.cable_distance import NoPlan
from app.perception.dilation_plan import DilationPlan
from app.perception.divergence import DivergenceKind
from app.perception.pipeline import perceive
from app.perception.push_plan import PushPlan
from app.scenes.synthetic import render_scene, tier_spec

SCENES = [
    (1, 11, {}),
    (2, 12, {"polarity": "dark_on_light"}),
    (3, 13, {}),
    (4, 14, {}),
    (4, 15, {"curve_style": "wild"}),
    (3, 16, {"noise_sigma": 6.0, "blur_sigma": 1.2}),
]


def _hub_distance(result, pts: np.ndarray) -> float:
    """The least distance from any of ``pts`` to a hub's outline (0 inside) or plug."""
    best = np.inf
    for hub in result.hubs:
        contour = hub.corners.astype(np.float32).reshape(-1, 1, 2)
        for x, y in np.atleast_2d(pts):
            best = min(best, max(0.0, -cv2.pointPolygonTest(contour, (float(x), float(y)), True)))
    for c in result.connectors:
        if c.hub is None:
            continue
        a = np.asarray(c.xy, float)
        b = np.asarray(c.exit_xy if c.exit_xy is not None else c.xy, float)
        ab = b - a
        q = np.atleast_2d(pts)
        t = np.clip(((q - a) @ ab) / max(float(ab @ ab), 1e-9), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(q - (a + t[:, None] * ab), axis=1).min()))
    return best


def _clearance(seg, pts: np.ndarray) -> np.ndarray:
    exact = ndimage.distance_transform_edt(seg.mask == 0) / seg.scale
    q = seg.to_work(np.atleast_2d(pts))
    return ndimage.map_coordinates(exact, [q[:, 1], q[:, 0]], order=1, mode="nearest")


@pytest.mark.parametrize(("tier", "seed", "look"), SCENES)
def test_every_plan_of_a_generated_scene_keeps_its_clearance(cfg, tier, seed, look):
    spec = tier_spec(tier, width=1280, height=720, **look)
    result = perceive(render_scene(spec, seed=seed).image, cfg)
    assert len(result.plans) == len(result.divergence_points)
    w_px = result.cable_width_px
    d_safe = cfg.plans.gripper_clearance_widths * w_px
    tau_o = max(cfg.plans.dilation_open_widths, cfg.plans.gripper_clearance_widths) * w_px
    keep_out = cfg.plans.hub_clearance_widths * w_px
    assert result.hubs
    made = 0
    for point, plan in zip(result.divergence_points, result.plans, strict=True):
        if isinstance(plan, NoPlan):
            assert plan.reason and plan.xy == point.xy
            continue
        made += 1
        # A dilation's p* keeps the open fingers' reach from hubs and plugs, a push's whole
        # path the gripper's width; the working grid rounds the zone's edge by about a
        # working pixel.
        where = plan.path if isinstance(plan, PushPlan) else np.asarray(plan.point_xy)
        keep = d_safe if isinstance(plan, PushPlan) else keep_out
        assert _hub_distance(result, where) >= keep - 2.0 / result.segmentation.scale
        if point.kind is DivergenceKind.TANGENTIAL:
            assert isinstance(plan, PushPlan)
            clear = _clearance(result.segmentation, plan.path)
            assert clear[0] >= d_safe - 0.5  # interpolation of the exact map, not the planner's
            np.testing.assert_allclose(plan.path[plan.through_index], point.xy, atol=1e-6)
            low = np.flatnonzero(clear < d_safe - 0.5)
            if len(low):
                # One contact stretch, around the divergence point.
                assert plan.contact is not None
                c0, c1 = plan.contact
                assert c0 <= plan.through_index <= c1
                assert c0 <= low.min() and low.max() <= c1
            assert (plan.path >= 0).all()
            assert (plan.path[:, 0] <= result.width - 1).all()
            assert (plan.path[:, 1] <= result.height - 1).all()
        else:
            assert isinstance(plan, DilationPlan)
            assert _clearance(result.segmentation, plan.point_xy)[0] >= tau_o - 0.5
            reach = cfg.plans.dilation_search_radius_widths * w_px
            assert np.linalg.norm(np.subtract(plan.point_xy, point.xy)) <= reach + 1.0
    # Most points of a real scene get a plan (a refusal is honest, but should be the exception).
    if len(result.plans) >= 3:
        assert made >= len(result.plans) // 2


def _key(plan) -> tuple:
    """What tells two plans apart: their kind and their points (or reason)."""
    if isinstance(plan, PushPlan):
        return ("push", plan.start_xy, plan.through_xy, plan.end_xy)
    if isinstance(plan, DilationPlan):
        return ("dilation", plan.point_xy)
    return ("none", plan.reason)


def test_a_tangential_point_where_no_push_fits_gets_a_dilation_when_asked(cfg):
    """With ``plans.dilation_where_no_push`` the same points get the same pushes; where no
    push fits, a dilation in open space near the point, or no plan saying why neither fits."""
    fallback = dataclasses.replace(
        cfg, plans=dataclasses.replace(cfg.plans, dilation_where_no_push=True)
    )
    assert not cfg.plans.dilation_where_no_push  # the paper's rule by default
    given = neither = 0
    # scenes with tangential points where no push fits (found by a scan of seeds 20-39): on
    # the first two a dilation fits, on the third none does
    for tier, seed, look in ((2, 24, {}), (4, 32, {}), (3, 24, {})):
        image = render_scene(tier_spec(tier, width=1280, height=720, **look), seed=seed).image
        plain, asked = perceive(image, cfg), perceive(image, fallback)
        assert [d.xy for d in plain.divergence_points] == [d.xy for d in asked.divergence_points]
        w_px = asked.cable_width_px
        tau_o = max(cfg.plans.dilation_open_widths, cfg.plans.gripper_clearance_widths) * w_px
        for point, before, after in zip(
            asked.divergence_points, plain.plans, asked.plans, strict=True
        ):
            if not (point.kind is DivergenceKind.TANGENTIAL and isinstance(before, NoPlan)):
                assert _key(after) == _key(before)
            elif isinstance(after, DilationPlan):
                given += 1
                assert _clearance(asked.segmentation, after.point_xy)[0] >= tau_o - 0.5
                reach = cfg.plans.dilation_search_radius_widths * w_px
                assert np.linalg.norm(np.subtract(after.point_xy, point.xy)) <= reach + 1.0
            else:
                neither += 1
                assert isinstance(after, NoPlan) and "; nor a dilation: " in after.reason
    assert given >= 1 and neither >= 1
