"""The junction guide: its crop (geometry in cable widths), its model file, and what it does to
the tracer."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from app.config import load_perception_config
from app.perception.junction_model import (
    CENTRE_AHEAD_WIDTHS,
    CROP_PX,
    DEFAULT_MODEL_FILE,
    HEADING_BINS_DEG,
    PX_PER_WIDTH,
    JunctionCropper,
    JunctionModel,
    JunctionModelError,
    crop_transform,
    load_junction_model,
    soft_label,
    to_crop,
)
from app.perception.types import Polarity


def _line_image(h: int, w: int, width: float, angle: float, level: float, table: float):
    """A grey image with one straight cable through its centre at ``angle``."""
    gray = np.full((h, w), table, np.float32)
    c = np.array([w / 2, h / 2])
    d = np.array([math.cos(angle), math.sin(angle)]) * 2 * max(h, w)
    p0, p1 = (c - d).astype(int), (c + d).astype(int)
    cv2.line(gray, tuple(p0), tuple(p1), float(level), max(1, round(width)), cv2.LINE_AA)
    mask = (np.abs(gray - table) > 0.5 * abs(level - table)).astype(np.uint8)
    return gray, mask


def junction_crop(gray, mask, polarity, contrast, width, point, heading, history):
    return JunctionCropper(gray, mask, polarity, contrast, width).crop(point, heading, history)


@pytest.mark.parametrize("angle_deg", [0.0, 37.0, 128.0, -100.0])
@pytest.mark.parametrize("width", [4.0, 6.0, 9.0])
def test_a_cable_along_the_heading_lies_along_the_crop_s_middle_row(angle_deg, width):
    a = math.radians(angle_deg)
    gray, mask = _line_image(400, 500, width, a, 200.0, 30.0)
    point = (250.0 - 2 * width * math.cos(a), 200.0 - 2 * width * math.sin(a))
    history = np.array([point[0] - 6 * width * math.cos(a), point[1] - 6 * width * math.sin(a)])
    history = np.linspace(history, np.array(point), 10)
    crop = junction_crop(gray, mask, Polarity.LIGHT_ON_DARK, 170.0, width, point, a, history)
    assert crop.shape == (3, CROP_PX, CROP_PX) and crop.dtype == np.float32
    rows = crop[1].mean(axis=1)
    mid = 0.5 * (CROP_PX - 1)
    centre = float((rows * np.arange(CROP_PX)).sum() / rows.sum())
    assert abs(centre - mid) < 1.0  # the cable runs along the middle row
    # About one width (PX_PER_WIDTH crop pixels) thick, whatever its width in pixels.
    assert rows.sum() == pytest.approx(PX_PER_WIDTH, rel=0.35)
    # The cable is the bright side, over its contrast: about 1 on it, 0 off it.
    assert crop[0][int(round(mid)), :].mean() == pytest.approx(1.0, abs=0.25)
    assert abs(np.median(crop[0][:5])) < 0.05
    # The history lies behind the point, on the middle row, and not ahead of it.
    trail = crop[2]
    point_u = mid - CENTRE_AHEAD_WIDTHS * PX_PER_WIDTH
    cols = np.flatnonzero(trail.max(axis=0) > 0.3)
    assert cols.max() <= point_u + 2 and cols.min() < point_u - 4 * PX_PER_WIDTH
    ys = np.flatnonzero(trail.max(axis=1) > 0.3)
    assert abs(ys.mean() - mid) < 1.0


def test_dark_cables_on_a_light_table_give_the_same_crop():
    a = math.radians(20.0)
    light, mask = _line_image(300, 300, 6.0, a, 210.0, 40.0)
    dark, _ = _line_image(300, 300, 6.0, a, 40.0, 210.0)
    args = (6.0, (150.0, 150.0), a, np.array([[140.0, 146.4], [150.0, 150.0]]))
    c1 = junction_crop(light, mask, Polarity.LIGHT_ON_DARK, 170.0, *args)
    c2 = junction_crop(dark, mask, Polarity.DARK_ON_LIGHT, 170.0, *args)
    assert np.abs(c1 - c2).max() < 0.02


def test_crop_coordinates_round_trip():
    m = crop_transform((100.0, 80.0), 0.7, 6.0)
    crop_pts = np.array([[0.0, 0.0], [63.0, 10.0], [31.5, 31.5]])
    work = crop_pts @ m[:, :2].T + m[:, 2]
    assert np.allclose(to_crop(m, work), crop_pts)
    # The point itself is CENTRE_AHEAD_WIDTHS widths behind the crop's centre.
    u, v = to_crop(m, np.array([100.0, 80.0]))[0]
    assert u == pytest.approx(31.5 - CENTRE_AHEAD_WIDTHS * PX_PER_WIDTH)
    assert v == pytest.approx(31.5)


def test_soft_label_peaks_at_the_heading():
    p = soft_label(22.0)
    assert p.sum() == pytest.approx(1.0)
    assert abs(HEADING_BINS_DEG[int(np.argmax(p))] - 22.0) <= 3.75


def test_a_missing_or_broken_model_file_is_one_clear_error(tmp_path):
    with pytest.raises(JunctionModelError, match="not found"):
        JunctionModel(tmp_path / "none.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(JunctionModelError, match="not a usable ONNX model"):
        JunctionModel(bad)


def test_the_committed_model_gives_a_probability_per_heading_bin():
    model = JunctionModel(DEFAULT_MODEL_FILE)
    gray, mask = _line_image(300, 300, 6.0, 0.0, 200.0, 30.0)
    crop = junction_crop(
        gray,
        mask,
        Polarity.LIGHT_ON_DARK,
        170.0,
        6.0,
        (140.0, 150.0),
        0.0,
        np.array([[100.0, 150.0], [140.0, 150.0]]),
    )
    p = model.probabilities(crop)
    assert p.shape == HEADING_BINS_DEG.shape and p.sum() == pytest.approx(1.0, abs=1e-5)
    # A straight lone cable: it goes straight on.
    assert abs(HEADING_BINS_DEG[int(np.argmax(p))]) <= 7.5


def test_the_config_names_the_committed_model_and_turns_the_guide_on():
    cfg = load_perception_config(None).tracer
    assert cfg.junction_guide_weight == 1.0 and cfg.junction_guide_smoothing == 0.5
    assert DEFAULT_MODEL_FILE.name in cfg.junction_model_file
    assert isinstance(load_junction_model(cfg), JunctionModel)


def test_the_pipeline_uses_the_guide_when_configured_and_names_a_missing_model(tmp_path):
    from dataclasses import replace

    from app.perception.pipeline import perceive
    from app.scenes.synthetic import render_scene, tier_spec

    base = load_perception_config(None)
    on = replace(base, tracer=replace(base.tracer, junction_guide_weight=1.0))
    scene = render_scene(tier_spec(2, 960, 540), 78)
    assert len(perceive(scene.image, on).traces) >= 4
    missing = replace(on.tracer, junction_model_file=str(tmp_path / "gone.onnx"))
    with pytest.raises(JunctionModelError, match=r"gone\.onnx.*not found"):
        perceive(scene.image, replace(on, tracer=missing))


def test_on_scenes_never_trained_on_it_finds_the_way_near_other_cables():
    """Crops where another cable comes within three widths, from randomised scenes (widths,
    contrast, blur, noise, polarity, cluttered tables) of seeds no training run uses."""
    from app.learning.junction_data import junction_scene, scene_samples

    model = JunctionModel(DEFAULT_MODEL_FILE)
    cfg = load_perception_config(None).segmentation
    errors, straight_on = [], []
    for seed in (30_000_000, 30_000_001, 30_000_002):
        image, truth = junction_scene(seed)
        crops, labels = scene_samples(
            image, truth, cfg, np.random.default_rng(seed), 80, near_share=1.0
        )
        true = HEADING_BINS_DEG[np.argmax(labels, axis=1)]
        guessed = [
            HEADING_BINS_DEG[np.argmax(model.probabilities(c.astype(np.float32)))] for c in crops
        ]
        errors.extend(np.abs(np.array(guessed) - true))
        straight_on.extend(np.abs(true))
    errors, straight_on = np.array(errors), np.array(straight_on)
    assert len(errors) >= 200
    within = float(np.mean(errors <= 10.0))
    assert within >= 0.9
    assert within >= float(np.mean(straight_on <= 10.0)) + 0.25


def _tracer(seg, starts, tracer_cfg, guide):
    """A tracer over ``seg`` from ``starts``, with no hubs, asking ``guide`` as configured."""
    from app.perception.connectors import arrival_labels
    from app.perception.tracer import CableTracer

    return CableTracer(
        seg,
        starts,
        np.zeros(seg.mask.shape, np.int32),
        arrival_labels(seg, starts, tracer_cfg.arrive_radius_widths),
        tracer_cfg,
        guide,
    )


def test_the_tracer_consults_the_guide_near_other_cables_and_not_at_weight_zero():
    from dataclasses import replace

    from app.perception.connectors import connectors_from_points
    from app.perception.segmentation import segment_cables
    from app.scenes.synthetic import render_scene, tier_spec

    cfg = load_perception_config(None)
    scene = render_scene(tier_spec(3, 960, 540), 77)
    seg = segment_cables(scene.image, cfg.segmentation)
    ends = [tuple(c["path"][0]) for c in scene.ground_truth["cables"]]
    starts = connectors_from_points(ends)
    model = JunctionModel(DEFAULT_MODEL_FILE)

    def traced(tracer_cfg, guide):
        tracer = _tracer(seg, starts, tracer_cfg, guide)
        return [tracer.trace(s).path for s in starts], tracer.guided_steps

    off = replace(cfg.tracer, junction_guide_weight=0.0)
    plain, none_guided = traced(off, None)
    ignored, zero_guided = traced(off, model)
    guided, n_guided = traced(replace(cfg.tracer, junction_guide_weight=1.0), model)
    assert none_guided == zero_guided == 0 and n_guided > 0
    assert all(np.array_equal(a, b) for a, b in zip(plain, ignored, strict=True))
    # A tier-3 scene has crossings: the guide changes some trace somewhere.
    assert any(
        a.shape != b.shape or not np.allclose(a, b) for a, b in zip(plain, guided, strict=True)
    )


class _CountingGuide:
    """A guide with no opinion (every heading alike) that counts how often it is asked."""

    def __init__(self) -> None:
        self.calls = 0

    def probabilities(self, crop: np.ndarray) -> np.ndarray:
        self.calls += 1
        return np.full(len(HEADING_BINS_DEG), 1.0 / len(HEADING_BINS_DEG))


def _guide_calls_from_the_first_end(paths: list[np.ndarray]) -> int:
    """How often the tracer, guide on, asks the guide on the trace from ``paths[0]``'s start."""
    from dataclasses import replace

    from app.perception.connectors import connectors_from_points
    from app.perception.segmentation import segment_cables
    from app.scenes.synthetic import SceneSpec, render_paths

    spec = SceneSpec(width=900, height=400, table_level=40, cable_level=220, cable_width_px=9.0)
    scene = render_paths(paths, spec, seed=2)
    cfg = load_perception_config(None)
    seg = segment_cables(scene.image, cfg.segmentation)
    starts = connectors_from_points([tuple(p[0]) for p in paths])
    tracer_cfg = replace(cfg.tracer, junction_guide_weight=1.0)
    guide = _CountingGuide()
    trace = _tracer(seg, starts, tracer_cfg, guide).trace(starts[0])
    assert len(trace.path) > 50  # it traced the cable
    return guide.calls


def test_the_guide_is_asked_only_once_the_trace_is_as_long_as_its_history():
    w = 9.0
    a = np.array([[60.0, 200.0], [860.0, 200.0]])
    # Beside a from its start for 3 widths (as cables leave a hub's plugs), then away at 60°.
    bend = np.array([60.0 + 3 * w, 200.0 + 1.3 * w])
    b = np.vstack([[60.0, 200.0 + 1.3 * w], bend, bend + 160.0 * np.array([0.5, 0.866])])
    assert _guide_calls_from_the_first_end([a, b]) == 0
    # The same cable b crossing a steeply 30 widths on: asked there.
    c = np.array([[60.0 + 30 * w - 100.0, 360.0], [60.0 + 30 * w + 100.0, 40.0]])
    assert _guide_calls_from_the_first_end([a, c]) > 0


class _ScriptedGuide:
    """A guide that gives the distributions it was handed, one per question, in order."""

    def __init__(self, answers: list[np.ndarray]) -> None:
        self.answers = list(answers)

    def probabilities(self, crop: np.ndarray) -> np.ndarray:
        return self.answers.pop(0)


def _peaked(deg: float, spread: float = 12.0) -> np.ndarray:
    p = np.exp(-0.5 * ((HEADING_BINS_DEG - deg) / spread) ** 2) + 1e-4
    return p / p.sum()


def test_the_guide_s_answer_is_mixed_with_its_answer_a_step_before_at_the_same_directions():
    """With ``junction_guide_smoothing`` s, the guide's answer at a step is (1 - s) of its own
    and s of the one it gave at the step before, read at the same directions on the table
    (that one was relative to the heading then); a step after one where it was not asked, or
    with s = 0, its answer stands alone."""
    from dataclasses import replace

    from app.perception.connectors import connectors_from_points
    from app.perception.segmentation import segment_cables
    from app.perception.tracer import CableTracer
    from app.scenes.synthetic import SceneSpec, render_paths

    a = np.array([[60.0, 200.0], [860.0, 200.0]])
    spec = SceneSpec(width=900, height=400, table_level=40, cable_level=220, cable_width_px=9.0)
    scene = render_paths([a], spec, seed=2)
    cfg = load_perception_config(None)
    seg = segment_cables(scene.image, cfg.segmentation)
    starts = connectors_from_points([tuple(a[0])])
    points = [tuple(seg.to_work(np.array([x, 200.0]))) for x in np.arange(60.0, 400.0, 6.0)]
    first, second = _peaked(-20.0), _peaked(25.0)
    turned = np.radians(10.0)  # the trace turned left by 10 degrees between the two steps

    def priors(share: float, gap: int) -> tuple[np.ndarray, np.ndarray, CableTracer]:
        tracer_cfg = replace(cfg.tracer, junction_guide_weight=1.0, junction_guide_smoothing=share)
        tracer = _tracer(seg, starts, tracer_cfg, _ScriptedGuide([first, second]))
        n = 40
        x, y = points[n - 1]
        one = tracer._guide_prior(x, y, 0.0, points[:n])
        x, y = points[n - 1 + gap]
        two = tracer._guide_prior(x, y, turned, points[: n + gap])
        return one, two, tracer

    def prior_of(p: np.ndarray, tracer: CableTracer) -> np.ndarray:
        q = np.interp(np.degrees(tracer._deltas), HEADING_BINS_DEG, p)
        return np.log(q + 1e-3)

    one, two, tracer = priors(0.5, gap=1)
    assert np.allclose(one, prior_of(first, tracer))
    # The first answer's -20 degrees (from the heading then) is this step's -30.
    first_here = np.interp(HEADING_BINS_DEG + 10.0, HEADING_BINS_DEG, first, left=0, right=0)
    assert np.allclose(two, prior_of(0.5 * second + 0.5 * first_here, tracer))
    _, two_apart, tracer = priors(0.5, gap=2)
    assert np.allclose(two_apart, prior_of(second, tracer))
    _, two_alone, tracer = priors(0.0, gap=1)
    assert np.allclose(two_alone, prior_of(second, tracer))
