"""Hubs and connectors, found in the image alone; free cable ends when there is no hub."""

from __future__ import annotations

import cv2
import numpy as np

from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.perception_bench import connectors_match
from app.perception.connectors import free_cable_ends
from app.perception.hubs import detect_hubs
from app.perception.pipeline import perceive
from app.perception.segmentation import segment_cables
from app.scenes.synthetic import cable_mask, render_paths, render_scene, tier_spec
from tests.perception.conftest import hubs_for, spec, wave


def test_every_connector_found_and_none_invented(cfg):
    """The issue's bar: all connectors found, none invented, on at least 95% of scenes
    (here over both polarities, all tiers, several seeds)."""
    misses = []
    scenes = 0
    for polarity in ("light_on_dark", "dark_on_light"):
        for tier in (1, 2, 3, 4):
            for seed in range(3):
                s = tier_spec(tier, width=960, height=540, polarity=polarity)
                scene = render_scene(s, seed=seed)
                gt = SceneGroundTruth.from_dict(scene.ground_truth)
                scenes += 1
                if not connectors_match(gt, perceive(scene.image, cfg)):
                    misses.append((polarity, tier, seed))
    assert len(misses) <= 0.05 * scenes, misses


def test_hub_boxes_match_the_drawn_hubs(cfg):
    scene = render_scene(tier_spec(2, width=1280, height=720), seed=4)
    seg = segment_cables(scene.image, cfg.segmentation)
    hubs = detect_hubs(seg, cfg.hubs)
    true = sorted(scene.ground_truth["hubs"])
    assert len(hubs) == len(true)
    tol = 2.0 * scene.ground_truth["cable_width_px"]
    for hub, box in zip(hubs, true, strict=True):
        assert np.allclose(hub.box, box, atol=tol), (hub.box, box)


def test_each_connector_heads_into_its_cable(cfg):
    scene = render_scene(tier_spec(1, width=960, height=540), seed=8)
    result = perceive(scene.image, cfg)
    for c in result.connectors:
        hub = result.hubs[c.hub]
        centre = hub.corners.mean(axis=0)
        start = np.array(c.exit_xy if c.exit_xy is not None else c.xy)
        away = start - centre
        heading = np.array([np.cos(c.heading_rad), np.sin(c.heading_rad)])
        assert float(np.dot(away, heading)) > 0.0  # away from the hub, not into it


def test_without_hubs_the_free_cable_ends_are_the_connectors(cfg):
    w, h = 960, 540
    paths = [wave(120, 840, 200, 60, 1.0), wave(150, 800, 360, 70, 1.5, 0.5)]
    scene = render_paths(paths, spec(w, h, 6.0), seed=1)
    result = perceive(scene.image, cfg)
    assert any("no hub" in warning for warning in result.warnings)
    ends = np.array([p[i] for p in paths for i in (0, -1)])
    found = np.array([c.xy for c in result.connectors])
    assert len(found) == 4
    d = np.linalg.norm(ends[:, None] - found[None], axis=2)
    assert (d.min(axis=1) < 3.0 * 6.0).all()


def test_no_free_ends_on_a_closed_loop(cfg):
    t = np.linspace(0, 2 * np.pi, 400)
    ring = np.stack([480 + 150 * np.cos(t), 270 + 120 * np.sin(t)], axis=1)
    scene = render_paths([ring], spec(960, 540, 6.0), seed=0)
    seg = segment_cables(scene.image, cfg.segmentation)
    assert free_cable_ends(seg, cfg.hubs) == []


def test_odd_number_of_connectors_is_reported_and_marked(cfg):
    w, h = 960, 540
    hubs = hubs_for(w, h, 6.0)
    left_edge, right_edge = hubs[0][2], hubs[1][0]
    cy = h / 2
    # Two full cables and a third that ends loose in the middle of the table.
    paths = [
        wave(left_edge, right_edge, cy - 30, 80, 1.0),
        wave(left_edge, right_edge, cy + 30, 90, 1.5, 1.0),
        np.stack([np.linspace(left_edge, 430, 300), np.full(300, cy)], axis=1),
    ]
    scene = render_paths(paths, spec(w, h, 6.0), seed=3, hubs=hubs)
    result = perceive(scene.image, cfg)
    # Its loose end, on bare table with nothing dark beyond it, is no connector.
    assert len(result.connectors) == 5
    assert any("odd number" in warning for warning in result.warnings)
    unpaired = [c.id for c in result.connectors if c.id not in result.paired_connectors]
    assert unpaired  # the loose cable's connector is marked, and its trace still reported
    assert any(cab.connectors[0] in unpaired for cab in result.cables)


def test_connectors_are_exact_when_cables_curl_back_by_the_hub(cfg):
    """Wild cables hook and curl right beside the hubs: a bend near a hub, or a cable touching
    its side, must not become a connector, and each plug must keep its own cable."""
    misses = []
    for tier in (1, 2, 3, 4):
        for seed in range(3):
            s = tier_spec(tier, width=960, height=540, curve_style="wild")
            scene = render_scene(s, seed=100 + seed)
            gt = SceneGroundTruth.from_dict(scene.ground_truth)
            if not connectors_match(gt, perceive(scene.image, cfg)):
                misses.append((tier, seed))
    assert len(misses) <= 1, misses


def test_a_blotchy_table_has_no_hubs_of_its_own(cfg):
    """Dark patches of a textured table fade out; hubs end in a step. Only the two drawn hubs
    are found, on light and dark tables, and every connector with them."""
    for seed in range(4):
        for polarity in ("light_on_dark", "dark_on_light"):
            look = {"texture_strength": 10.0, "polarity": polarity}
            scene = render_scene(tier_spec(2, width=1280, height=720, **look), seed)
            hubs = detect_hubs(segment_cables(scene.image, cfg.segmentation), cfg.hubs)
            true = scene.ground_truth["hubs"]
            assert len(hubs) == len(true), (seed, polarity, [h.box for h in hubs])
            for hub, box in zip(hubs, sorted(true), strict=True):
                assert np.abs(np.subtract(hub.box, box)).max() <= 8, (seed, polarity)


def _two_cables_between_hubs(w: int, h: int, u: float, seed: int, **look):
    """Two wavy cables from the left hub to the right one."""
    hubs = hubs_for(w, h, u)
    left_edge, right_edge = hubs[0][2], hubs[1][0]
    paths = [
        wave(left_edge, right_edge, h / 2 - 4 * u, 70, 1.0),
        wave(left_edge, right_edge, h / 2 + 4 * u, 80, 1.5, 1.0),
    ]
    return render_paths(paths, spec(w, h, u, **look), seed=seed, hubs=hubs)


def _table_pixels(scene) -> np.ndarray:
    """Where the table shows: neither hub nor cable nor plug (nor a cable width beside them)."""
    gt = scene.ground_truth
    k = int(3 * gt["cable_width_px"]) | 1
    covered = cv2.dilate(cable_mask(gt), np.ones((k, k), np.uint8))
    for x0, y0, x1, y1 in gt["hubs"]:
        covered[int(y0) - 1 : int(y1) + 2, int(x0) - 1 : int(x1) + 2] = 1
    return covered == 0


def test_a_black_hub_among_dark_wood_grain_is_found(cfg):
    """Grain darker than the table by up to two thirds of the hub's own contrast, in stripes
    that touch the hubs: at the table's spread the hub merges with them; found above it."""
    w, h, u = 960, 540, 6.0
    for seed in range(3):
        scene = _two_cables_between_hubs(w, h, u, seed, table_level=70, cable_level=225)
        image = scene.image.astype(np.float32)
        x = np.arange(w, dtype=np.float32)[None, :]
        y = np.arange(h, dtype=np.float32)[:, None]
        grain = 0.5 + 0.5 * np.sin(2 * np.pi * (x + 12 * np.sin(y / 40.0)) / (3.5 * u))
        hub_contrast = 70.0 - float(np.median(scene.image[270, int(0.02 * w) + 10]))
        dark = (2 / 3) * hub_contrast * grain
        table = _table_pixels(scene)
        image[table] -= dark[table][:, None]
        rgb = np.clip(image, 0, 255).astype(np.uint8)
        hubs = detect_hubs(segment_cables(rgb, cfg.segmentation), cfg.hubs)
        true = sorted(scene.ground_truth["hubs"])
        assert len(hubs) == len(true), (seed, [hb.box for hb in hubs])
        for hub, box in zip(hubs, true, strict=True):
            assert np.allclose(hub.box, box, atol=2 * u), (seed, hub.box, box)


def test_the_cables_of_a_hub_that_is_not_found_are_traced_from_their_ends(cfg):
    """A round dark hub is no rectangle: the hub stage misses it. Its cables end against it,
    so their ends become connectors, and both cables are traced and paired."""
    w, h, u = 960, 540, 6.0
    scene = _two_cables_between_hubs(w, h, u, seed=2)
    x0, y0, x1, y1 = scene.ground_truth["hubs"][1]
    rgb = scene.image.copy()
    centre = (round((x0 + x1) / 2 + 2 * u), round((y0 + y1) / 2))
    shade = tuple(int(v) for v in scene.image[round((y0 + y1) / 2), round((x0 + x1) / 2)])
    cv2.circle(rgb, centre, round(0.5 * (y1 - y0) + 2 * u), shade, -1, cv2.LINE_AA)
    result = perceive(rgb, cfg)
    assert len(result.hubs) == 1
    assert len(result.connectors) == 4
    assert sum(c.hub is None for c in result.connectors) == 2
    assert len([cab for cab in result.cables if cab.resolved]) == 2


def test_a_cable_stopping_a_plug_and_more_short_of_its_hub_is_still_plugged_in(cfg):
    """The top cable's plug and last widths at the right hub do not show (a grey plug on a
    light table is in no mask): it stops 4 widths short of the hub, farther than the hub's own
    rule for a short gap allows. Its end, pointing at the hub, is that hub's connector."""
    w, h, u = 960, 540, 6.0
    scene = _two_cables_between_hubs(w, h, u, seed=1)
    x0 = scene.ground_truth["hubs"][1][0]
    top = np.array(min((c["path"] for c in scene.ground_truth["cables"]), key=lambda p: p[-1][1]))
    end_y = top[-1][1]
    rgb = scene.image.copy()
    rows = slice(round(end_y - 2.5 * u), round(end_y + 2.5 * u))
    cols = slice(round(x0 - 4 * u), round(x0) - 1)
    table = np.median(scene.image[rows, round(x0 - 12 * u) : round(x0 - 8 * u)], axis=(0, 1))
    noise = np.random.default_rng(0).normal(0.0, 2.0, rgb[rows, cols].shape[:2])[..., None]
    rgb[rows, cols] = np.clip(table + noise, 0, 255).astype(np.uint8)
    result = perceive(rgb, cfg)
    assert len(result.hubs) == 2
    assert len(result.connectors) == 4
    near_gap = [c for c in result.connectors if abs(c.xy[1] - end_y) < 3 * u and c.xy[0] > w / 2]
    assert len(near_gap) == 1 and near_gap[0].hub == 1, result.connectors
    assert len([cab for cab in result.cables if cab.resolved]) == 2


def test_cables_stopping_three_widths_short_of_their_hubs_are_all_plugged_in(cfg):
    """Every plug and the last 3 widths of every cable do not show (grey plugs on a light
    table): no cable touches a hub. Each cable end, pointing at its hub from within the hub's
    short-gap rule, is that hub's connector, at the hub's border where the true end is."""
    w, h, u = 960, 540, 6.0
    for gap in (2.8, 3.2, 3.6):
        scene = _two_cables_between_hubs(w, h, u, seed=1)
        gt = scene.ground_truth
        rgb = scene.image.copy()
        (_, _, lx1, _), (rx0, _, _, _) = sorted(gt["hubs"])
        table = np.median(scene.image[20:60, w // 2 - 20 : w // 2 + 20], axis=(0, 1))
        rng = np.random.default_rng(0)
        for cable in gt["cables"]:
            for x, y in (cable["path"][0], cable["path"][-1]):
                rows = slice(round(y - 2.5 * u), round(y + 2.5 * u))
                cols = (
                    slice(round(lx1) + 1, round(lx1 + gap * u))
                    if x < w / 2
                    else slice(round(rx0 - gap * u), round(rx0) - 1)
                )
                noise = rng.normal(0.0, 2.0, rgb[rows, cols].shape[:2])[..., None]
                rgb[rows, cols] = np.clip(table + noise, 0, 255).astype(np.uint8)
        result = perceive(rgb, cfg)
        assert len(result.hubs) == 2, gap
        on_hubs = [c.hub is not None for c in result.connectors]
        assert on_hubs == [True] * 4, (gap, result.connectors)
        assert connectors_match(SceneGroundTruth.from_dict(gt, "gaps"), result), gap
        assert len([cab for cab in result.cables if cab.resolved]) == 2, gap


def _bezier(p0, p1, p2, p3, n: int = 200) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)[:, None]
    return (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3


def _cable_curling_into_its_plug(u: float, dip: float, seed: int) -> np.ndarray:
    """An RGB scene drawn like another renderer's: grey plugs standing 1.5 widths off their
    hubs, and at the right hub the top cable comes down past its own plug, to just above the
    plug below, and curls back up into its plug's lower corner; the bottom cable runs
    straight into the plug below. ``dip``: how far (widths) the curl stays above that plug."""
    w, h = 960, 540
    hubs = hubs_for(w, h, u)
    (_, _, left_x1, _), (right_x0, _, _, _) = hubs
    plug_len, plug_w, gap = 3.0 * u, 2.0 * u, 1.5 * u
    ya, yb = h / 2 - 1.6 * u, h / 2 + 1.6 * u
    mouth = right_x0 - gap - plug_len  # where the right plugs' cables go in
    start_a = np.array([left_x1 + gap + 0.5 * plug_len, ya])
    start_b = np.array([left_x1 + gap + 0.5 * plug_len, yb])
    low = np.array([mouth - 0.3 * u, yb - (0.5 + dip) * u - 0.5 * plug_w])
    tip_a, tip_b = np.array([mouth + 0.6 * plug_len, ya]), np.array([mouth + 0.6 * plug_len, yb])
    top, bottom = np.array([w / 2, ya - 10 * u]), np.array([w / 2, yb + 10 * u])
    a = np.concatenate(
        [
            _bezier(start_a, start_a + [8 * u, 0], top - [12 * u, 0], top),
            _bezier(top, top + [12 * u, 0], low + [-8 * u, -6 * u], low)[1:],
            _bezier(low, low + [2 * u, 1.0 * u], tip_a - [1.5 * u, 0], tip_a, 60)[1:],
        ]
    )
    b = np.concatenate(
        [
            _bezier(start_b, start_b + [8 * u, 0], bottom - [12 * u, 0], bottom),
            _bezier(bottom, bottom + [12 * u, 0], tip_b - [12 * u, 0], tip_b)[1:],
        ]
    )
    rgb = render_paths([a, b], spec(w, h, u), seed=seed).image.copy()
    table = np.median(rgb[5:40, 5:40].reshape(-1, 3), axis=0)
    for x0, y0, x1, y1 in hubs:
        cv2.rectangle(rgb, (int(x0), int(y0)), (int(x1), int(y1)), (table * 0.35).tolist(), -1)
    for y in (ya, yb):
        for x0, x1 in ((left_x1 + gap, left_x1 + gap + plug_len), (mouth, right_x0 - gap)):
            corner0 = (int(x0), int(round(y - plug_w / 2)))
            corner1 = (int(x1), int(round(y + plug_w / 2)))
            cv2.rectangle(rgb, corner0, corner1, (200, 200, 200), -1)
    return rgb


def test_a_cable_curling_into_its_plug_past_the_next_one_keeps_its_own_plug(cfg):
    """Where a cable comes into its plug from the side, past the mouth of the plug beside it,
    each plug's trace must start along the cable that goes into that plug (where the cable
    leaves it), not along its neighbour's: then both cables resolve, from plug to plug."""
    for u, dip in ((5.0, 1.0), (6.0, 0.5), (6.0, 1.0), (7.0, 0.5)):
        result = perceive(_cable_curling_into_its_plug(u, dip, seed=0), cfg)
        assert len(result.connectors) == 4, (u, dip)
        resolved = sorted(sorted(cab.connectors) for cab in result.cables if cab.resolved)
        assert resolved == [[0, 2], [1, 3]], (u, dip, result.cables)
