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
