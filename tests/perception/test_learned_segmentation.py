"""Tests of the learned segmenter and the segmenter choice (app/perception/
learned_segmentation.py, app/perception/segmenters.py), with the committed model."""

from __future__ import annotations

import dataclasses
from dataclasses import replace

import numpy as np
import pytest

from app.config import SegmentationConfig
from app.errors import ConfigError
from app.evaluation.perception_bench import mask_iou
from app.perception.learned_segmentation import (
    DEFAULT_MODEL_FILE,
    ModelFileError,
    OnnxSegmenter,
    segment_cables_learned,
)
from app.perception.pipeline import perceive
from app.perception.segmenters import segment
from app.perception.types import Polarity
from app.scenes.synthetic import cable_mask, render_scene, tier_spec

# Scene seeds far from those the model was trained (0-2999) and validated on (10,000,000+).
SEEDS = (70_001, 70_002, 70_003, 70_004)


def _seg_cfg(cfg, **kw) -> SegmentationConfig:
    return dataclasses.replace(cfg.segmentation, **kw)


def test_the_committed_model_gives_a_probability_per_pixel():
    model = OnnxSegmenter(DEFAULT_MODEL_FILE)
    assert DEFAULT_MODEL_FILE.stat().st_size <= 10 * 1024 * 1024
    for h, w in ((540, 960), (301, 517), (64, 64)):  # any size, not only multiples of 16
        rgb = np.random.default_rng(h).integers(0, 256, (h, w, 3), dtype=np.uint8)
        prob = model.probability(rgb)
        assert prob.shape == (h, w) and prob.dtype == np.float32
        assert prob.min() >= 0.0 and prob.max() <= 1.0


@pytest.mark.parametrize("polarity", ["light_on_dark", "dark_on_light"])
def test_the_learned_mask_finds_the_cables_and_their_polarity(cfg, polarity):
    scene = render_scene(tier_spec(2, 960, 540, polarity=polarity), SEEDS[0])
    seg = segment_cables_learned(scene.image, _seg_cfg(cfg, segmenter="learned"))
    assert seg.polarity is Polarity(polarity)
    assert seg.probability is not None and seg.probability.shape[:2] == (540, 960)
    # The mask holds the cable's antialiased edge and its plugs: it measures a little wider
    # than the drawn centreline width (so does the classical mask).
    drawn = scene.ground_truth["cable_width_px"]
    assert drawn <= seg.cable_width_px <= 1.45 * drawn
    assert mask_iou(seg.mask, cable_mask(scene.ground_truth)) > 0.6


def test_on_cluttered_tables_the_learned_mask_beats_the_classical_one(cfg):
    ious = {"classical": [], "learned": []}
    for seed in SEEDS:
        scene = render_scene(tier_spec(1 + seed % 4, 960, 540, backdrop="cluttered"), seed)
        truth = cable_mask(scene.ground_truth)
        for name in ious:
            seg = segment(scene.image, _seg_cfg(cfg, segmenter=name))
            ious[name].append(mask_iou(seg.mask, truth))
    learned, classical = np.mean(ious["learned"]), np.mean(ious["classical"])
    assert learned >= classical + MARGIN, ious


MARGIN = 0.15
"""How much higher the learned mask's IoU is on cluttered tables, at least (measured: see the
model card)."""


def test_a_picture_without_cables_gives_an_empty_learned_mask(cfg):
    flat = np.full((360, 640, 3), 90, np.uint8)
    seg = segment_cables_learned(flat, _seg_cfg(cfg, segmenter="learned"))
    assert seg.is_empty and not seg.mask.any()


@pytest.mark.parametrize("segmenter", ["learned", "auto"])
def test_a_missing_model_file_is_an_error_naming_it(cfg, tmp_path, segmenter):
    missing = tmp_path / "nowhere.onnx"
    seg_cfg = _seg_cfg(cfg, segmenter=segmenter, model_file=str(missing))
    with pytest.raises(ModelFileError, match=r"nowhere\.onnx"):
        segment(np.zeros((64, 64, 3), np.uint8), seg_cfg)


def test_a_corrupt_model_file_is_an_error_naming_it(cfg, tmp_path):
    bad = tmp_path / "broken.onnx"
    bad.write_bytes(b"not a model" * 100)
    with pytest.raises(ModelFileError, match=r"broken\.onnx.*not a usable ONNX model"):
        OnnxSegmenter(bad)


def test_the_classical_segmenter_needs_no_model_file(cfg, tmp_path):
    scene = render_scene(tier_spec(1, 960, 540), SEEDS[1])
    seg_cfg = _seg_cfg(cfg, segmenter="classical", model_file=str(tmp_path / "none.onnx"))
    seg = segment(scene.image, seg_cfg)
    assert not seg.is_empty and seg.probability is None


def test_an_unknown_segmenter_is_refused_in_one_line(cfg):
    with pytest.raises(ConfigError, match=r"segmentation\.segmenter: must be one of"):
        _seg_cfg(cfg, segmenter="neural")


def test_the_pipeline_traces_a_cluttered_scene_better_with_the_default_segmenter(cfg):
    from app.evaluation.ground_truth import SceneGroundTruth
    from app.evaluation.metric import score_scene

    # One scene's score is one draw of the tracer's choices at its crossings (a mask a few
    # pixels different can flip one), so the segmenters are compared over the four scenes.
    scenes = [render_scene(tier_spec(1, 1280, 720, backdrop="cluttered"), s) for s in SEEDS]
    # The segmenter's own effect, with the tracer alone (no junction guide) ...
    alone = replace(cfg, tracer=replace(cfg.tracer, junction_guide_weight=0.0))
    # ... and with the default tracer (the junction guide on), which also rescues traces on
    # the classical mask: no worse on average by more than one decision at one crossing.
    for base, slack in ((alone, 0.0), (cfg, 5.0)):
        pct = {}
        for name in ("classical", cfg.segmentation.segmenter):
            seg_cfg = base.with_segmentation(segmenter=name)
            pct[name] = np.mean(
                [
                    score_scene(
                        SceneGroundTruth.from_dict(scene.ground_truth),
                        [c.path for c in perceive(scene.image, seg_cfg).cables],
                    ).percent_correct
                    for scene in scenes
                ]
            )
        assert pct[cfg.segmentation.segmenter] >= pct["classical"] - slack, (slack, pct)


@pytest.mark.parametrize(
    ("backdrop", "polarity", "chosen"),
    [
        ("plain", "light_on_dark", "classical"),
        ("plain", "dark_on_light", "classical"),
        ("cluttered", "light_on_dark", "learned"),
        ("cluttered", "dark_on_light", "learned"),
    ],
)
def test_auto_takes_the_learned_mask_on_clutter_only(cfg, backdrop, polarity, chosen):
    scene = render_scene(tier_spec(2, 960, 540, backdrop=backdrop, polarity=polarity), SEEDS[3])
    seg = segment(scene.image, _seg_cfg(cfg, segmenter="auto"))
    assert seg.source == chosen
    assert seg.probability is not None  # the map is kept for --debug whichever mask is used
