"""The single-cable tracer and bi-directional tracing, on hand-made scenes with known answers."""

from __future__ import annotations

import dataclasses
import time

import cv2
import numpy as np
import pytest

from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import followed_length, score_scene
from app.perception.connectors import arrival_labels, connectors_from_points
from app.perception.pipeline import perceive
from app.perception.segmentation import segment_cables
from app.perception.tracer import CableTracer
from app.perception.types import StopReason
from app.scenes.synthetic import render_paths
from tests.perception.conftest import hubs_for, spec, wave

W, H, CW = 960, 540, 6.0


def _scene(paths, seed=0, hubs=True, **look):
    return render_paths(
        paths, spec(W, H, CW, **look), seed=seed, hubs=hubs_for(W, H, CW) if hubs else None
    )


def _score(scene, result):
    """The §3 score of a result against the scene it was traced from."""
    gt = SceneGroundTruth.from_dict(scene.ground_truth)
    return score_scene(gt, [c.path for c in result.cables])


def _ends():
    hubs = hubs_for(W, H, CW)
    return hubs[0][2], hubs[1][0]


def test_two_cables_with_only_steep_crossings_are_traced_completely(cfg):
    x0, x1 = _ends()
    # Opposite-phase waves: every crossing between them is steep (about 60-90 degrees).
    paths = [wave(x0, x1, H / 2 - 12, 130, 2.0), wave(x0, x1, H / 2 + 12, 130, 2.0, np.pi)]
    for seed in range(3):
        scene = _scene(paths, seed=seed)
        result = perceive(scene.image, cfg)
        score = _score(scene, result)
        assert score.percent_correct > 98.0, seed
        assert score.pairs_correct == 2
        assert all(c.resolved for c in result.cables) and len(result.cables) == 2


@pytest.mark.parametrize(
    "look",
    [
        {"noise_sigma": 8.0},
        {"blur_sigma": 1.5},
        {"lighting_gradient": 0.5},
        {"polarity": "dark_on_light"},
        {"rim_strength": 0.0, "shading": 0.0},
        {"rim_strength": 0.0, "shading": 0.0, "polarity": "dark_on_light"},
    ],
    ids=["noise", "blur", "light", "dark-on-light", "flat", "flat-dark-on-light"],
)
def test_steep_crossings_survive_noise_blur_light_and_polarity(cfg, look):
    x0, x1 = _ends()
    paths = [wave(x0, x1, H / 2 - 12, 120, 1.5), wave(x0, x1, H / 2 + 12, 120, 1.5, np.pi)]
    scene = _scene(paths, seed=4, **look)
    result = perceive(scene.image, cfg)
    assert _score(scene, result).percent_correct > 95.0


def test_a_tangential_overlap_is_traced_at_least_up_to_it_from_both_ends(cfg):
    x0, x1 = _ends()
    # Cable B runs alongside cable A over its middle third (side by side, touching).
    xa = np.linspace(x0, x1, 900)
    ya = H / 2 - 10 + 40 * np.sin(np.linspace(0, np.pi, 900))
    a = np.stack([xa, ya], axis=1)
    t = np.linspace(0.0, 1.0, 900)
    bump = np.clip(np.abs(t - 0.5) / 0.17, 1.0, None) - 1.0  # 0 on the middle third
    yb = ya + 0.9 * CW + 45 * np.minimum(bump, 1.0) ** 2 * np.sign(t - 0.5)
    b = np.stack([xa, yb], axis=1)
    scene = _scene([a, b], seed=2)
    gt = SceneGroundTruth.from_dict(scene.ground_truth)
    result = perceive(scene.image, cfg)
    overlap_start = 0.30 * gt.cables[0].length_px  # the overlap spans about t in [0.33, 0.67]
    for cable in gt.cables:
        for reverse in (False, True):
            true_path = cable.path[::-1] if reverse else cable.path
            best = max(
                followed_length(true_path, tr.path, gt.cable_width_px, gt.px_per_cm)
                for tr in result.traces
            )
            assert best >= overlap_start, (cable.id, reverse, best)


def test_a_loop_and_a_self_crossing_are_followed(cfg):
    x0, x1 = _ends()
    t = np.linspace(0, 1, 1200)
    # A straight cable with one full loop in its middle.
    loop = np.clip((t - 0.4) / 0.2, 0, 1) * 2 * np.pi
    r = 60.0
    x = x0 + (x1 - x0) * t - r * np.sin(loop) * ((t > 0.4) & (t < 0.6))
    y = H / 2 - r * (1 - np.cos(loop))
    cable = np.stack([x, y], axis=1)
    scene = _scene([cable], seed=1)
    result = perceive(scene.image, cfg)
    assert _score(scene, result).percent_correct > 95.0


def test_a_short_gap_is_bridged_along_the_heading(cfg):
    x0, x1 = _ends()
    cable = wave(x0, x1, H / 2, 60, 1.0)
    scene = _scene([cable], seed=0)
    image = scene.image.copy()
    # Paint a gap of two cable widths across the cable, in the table's colour.
    mid = cable[len(cable) // 2]
    table = image[20, W // 2].tolist()
    cv2.circle(image, (int(mid[0]), int(mid[1])), int(CW), table, -1)
    assert _score(scene, perceive(image, cfg)).percent_correct > 95.0


def test_every_trace_ends_even_on_a_closed_ring(cfg):
    t = np.linspace(0, 2 * np.pi, 600)
    ring = np.stack([W / 2 + 200 * np.cos(t), H / 2 + 150 * np.sin(t)], axis=1)
    scene = _scene([ring], seed=0, hubs=False)
    started = time.perf_counter()
    result = perceive(scene.image, cfg, starts=[(W / 2 + 200, H / 2)])
    assert time.perf_counter() - started < 5.0
    (trace,) = result.traces
    assert trace.stop in (StopReason.LOOP, StopReason.MAX_LENGTH)
    # It went round the ring at least once before it stopped.
    assert trace.length_px > 0.9 * 2 * np.pi * 175


def test_a_cable_that_leaves_the_picture_stops_at_the_edge(cfg):
    x = np.linspace(100, W + 200, 800)
    cable = np.stack([x, H / 2 + 30 * np.sin(x / 90.0)], axis=1)
    scene = _scene([cable[x < W + 150]], seed=0, hubs=False)
    result = perceive(scene.image, cfg, starts=[(100.0, float(cable[0, 1]))])
    (trace,) = result.traces
    assert trace.stop is StopReason.IMAGE_EDGE
    assert trace.path[-1][0] > W - 3 * CW


def test_a_start_point_off_any_cable_is_reported_not_traced(cfg):
    x0, x1 = _ends()
    scene = _scene([wave(x0, x1, H / 2, 60, 1.0)], seed=0)
    result = perceive(scene.image, cfg, starts=[(W / 2, 30.0)])
    (trace,) = result.traces
    assert trace.stop is StopReason.NOT_ON_CABLE
    assert len(trace.path) == 1


def test_tracing_is_deterministic(cfg):
    x0, x1 = _ends()
    scene = _scene([wave(x0, x1, H / 2 - 12, 120, 2.0), wave(x0, x1, H / 2 + 12, 120, 2.0, 3.0)])
    a = perceive(scene.image, cfg)
    b = perceive(scene.image, cfg)
    assert len(a.traces) == len(b.traces)
    for ta, tb in zip(a.traces, b.traces, strict=True):
        assert np.array_equal(ta.path, tb.path)


def test_trace_points_are_dense_and_inside_the_image(cfg):
    x0, x1 = _ends()
    scene = _scene([wave(x0, x1, H / 2, 150, 2.5)], seed=3)
    result = perceive(scene.image, cfg)
    for cable in result.cables:
        steps = np.linalg.norm(np.diff(cable.path, axis=0), axis=1)
        assert steps.max() <= 3.0 + 1e-6
        assert (cable.path >= -0.5).all()
        assert (cable.path[:, 0] <= W - 0.5).all() and (cable.path[:, 1] <= H - 0.5).all()


def test_the_tracer_alone_from_a_point(cfg):
    x0, x1 = _ends()
    cable = wave(x0, x1, H / 2, 80, 1.0)
    scene = _scene([cable], seed=0, hubs=False)
    seg = segment_cables(scene.image, cfg.segmentation)
    starts = connectors_from_points([tuple(cable[0]), tuple(cable[-1])])
    tracer = CableTracer(
        seg,
        starts,
        np.zeros(seg.mask.shape, np.int32),
        arrival_labels(seg, starts, cfg.tracer.arrive_radius_widths),
        cfg.tracer,
    )
    trace = tracer.trace(starts[0])
    assert trace.stop is StopReason.CONNECTOR and trace.end_connector == 1


@pytest.mark.parametrize("angle_deg", [20.0, 30.0, 45.0])
def test_straight_cables_crossing_at_a_shallow_angle_are_traced_through(cfg, angle_deg):
    x0, x1 = _ends()
    x = np.linspace(x0, x1, 700)
    slope = np.tan(np.radians(angle_deg / 2.0))
    # Two straight cables crossing in the middle, flattened where they near the hubs.
    paths = [
        np.stack([x, np.clip(H / 2 + s * (x - (x0 + x1) / 2) * slope, H / 2 - 50, H / 2 + 50)], 1)
        for s in (1.0, -1.0)
    ]
    for seed in range(2):
        scene = _scene(paths, seed=seed)
        assert _score(scene, perceive(scene.image, cfg)).percent_correct > 97.0


def test_cables_lying_side_by_side_are_each_kept_to_their_own_lane(cfg):
    x0, x1 = _ends()
    t = np.linspace(0.0, 1.0, 900)
    ya = H / 2 - 20 + 60 * np.sin(np.pi * t) ** 2 * np.sin(2 * np.pi * t)
    # B touches A (centres one width apart) over the middle 40%, without crossing it.
    apart = 40.0 * np.clip((np.abs(t - 0.5) - 0.2) / 0.1, 0.0, 1.0)
    paths = [
        np.stack([x0 + (x1 - x0) * t, ya], 1),
        np.stack([x0 + (x1 - x0) * t, ya + CW + apart], 1),
    ]
    scene = _scene(paths, seed=1)
    assert _score(scene, perceive(scene.image, cfg)).percent_correct > 97.0


def test_a_trace_back_at_its_own_hub_is_not_a_pair_unless_configured(cfg):
    hubs = hubs_for(W, H, CW)
    edge = hubs[0][2]
    cy = H / 2
    # One cable leaves the left hub, swings out over the table and comes back to the same hub.
    t = np.linspace(0.0, 1.0, 700)
    x = edge + 520.0 * np.sin(np.pi * t)
    y = cy - 25.0 + 50.0 * t + 120.0 * np.sin(2 * np.pi * t)
    scene = render_paths([np.stack([x, y], 1)], spec(W, H, CW), seed=0, hubs=hubs)
    strict = perceive(scene.image, cfg)
    assert len(strict.connectors) == 2
    assert not any(c.resolved for c in strict.cables)
    # Each trace is back at the hub it started from, at the other connector: named, not paired.
    assert all(t.stop is StopReason.OWN_HUB for t in strict.traces)
    assert sorted((t.start_connector, t.end_connector) for t in strict.traces) == [(0, 1), (1, 0)]
    lenient_cfg = dataclasses.replace(
        cfg, tracer=dataclasses.replace(cfg.tracer, same_hub_pairs=True)
    )
    lenient = perceive(scene.image, lenient_cfg)
    assert [c.resolved for c in lenient.cables] == [True]


def test_a_start_a_plugs_length_short_of_the_cable_still_reaches_it(cfg):
    """A user's start on a plug the mask does not hold lies about 3 widths before the cable."""
    from app.perception.types import StopReason
    from app.scenes.synthetic import render_paths
    from tests.perception.conftest import spec, wave

    path = wave(200.0, 800.0, 270.0, 60.0, 1.0)
    scene = render_paths([path], spec(cable_width_px=6.0), seed=2)
    width = scene.ground_truth["cable_width_px"]
    start = (path[0, 0] - 3.5 * width, path[0, 1])
    result = perceive(scene.image, cfg, starts=[start])
    trace = result.traces[0]
    assert trace.stop is not StopReason.NOT_ON_CABLE
    assert np.asarray(trace.path)[:, 0].max() > 700.0  # it followed the cable across
    far = (path[0, 0] - 8.0 * width, path[0, 1])  # too far from any cable: an honest refusal
    assert perceive(scene.image, cfg, starts=[far]).traces[0].stop is StopReason.NOT_ON_CABLE


def test_a_cable_curling_past_the_next_plug_is_traced_on_past_it(cfg):
    """A wild tier-1 scene (seed 101006, the generator's "curl at the plug") where the cable
    from connector 2 curls round past the mouth of plug 3 beside it: the tracer's curvature
    carries it round into plug 3, back at its own hub. Traced again with plug 3 closed, it
    goes on along its cable to the other hub; with the retries off it stays wrong."""
    from app.scenes.synthetic import render_scene, tier_spec

    scene = render_scene(tier_spec(1, 1920, 1080, curve_style="wild"), 101006)
    gt = SceneGroundTruth.from_dict(scene.ground_truth)
    off = dataclasses.replace(cfg, tracer=dataclasses.replace(cfg.tracer, own_hub_retries=0))
    before = perceive(scene.image, off)
    after = perceive(scene.image, cfg)
    assert [c.id for c in after.connectors] == [c.id for c in before.connectors]

    def from_2(result):
        return next(t for t in result.traces if t.start_connector == 2)

    assert from_2(before).stop is StopReason.OWN_HUB and from_2(before).end_connector == 3
    again = from_2(after)
    assert again.stop is StopReason.CONNECTOR
    assert after.connectors[again.end_connector].hub != after.connectors[2].hub
    # It ends at the far end of its own cable: the true cable that starts nearest it ends
    # nearest the connector it reached.
    start, end = np.asarray(again.path[0]), np.asarray(after.connectors[again.end_connector].xy)
    ends = [np.asarray(c.path)[[0, -1]] for c in gt.cables]
    own = min(ends, key=lambda e: np.linalg.norm(e - start, axis=1).min())
    far = own[int(np.argmax(np.linalg.norm(own - start, axis=1)))]
    assert np.linalg.norm(far - end) < 3.0 * gt.cable_width_px
    score_before = score_scene(gt, [c.path for c in before.cables]).percent_correct
    score_after = score_scene(gt, [c.path for c in after.cables]).percent_correct
    assert score_after > score_before + 10.0


def test_a_long_trace_back_at_its_own_hub_is_not_traced_again(cfg):
    """The retry is for turns near the start: a trace that swings out over the table and comes
    back to its own hub is left as it was (and stays unpaired)."""
    hubs = hubs_for(W, H, CW)
    edge = hubs[0][2]
    t = np.linspace(0.0, 1.0, 700)
    x = edge + 520.0 * np.sin(np.pi * t)
    y = H / 2 - 25.0 + 50.0 * t + 120.0 * np.sin(2 * np.pi * t)
    scene = render_paths([np.stack([x, y], 1)], spec(W, H, CW), seed=0, hubs=hubs)
    calls = []
    original = CableTracer._trace_once

    def counted(self, *args):
        calls.append(args[-1])
        return original(self, *args)

    CableTracer._trace_once = counted
    try:
        result = perceive(scene.image, cfg)
    finally:
        CableTracer._trace_once = original
    assert all(t.stop is StopReason.OWN_HUB for t in result.traces)
    assert calls == [(), ()]  # one pass per connector, none with a plug closed
