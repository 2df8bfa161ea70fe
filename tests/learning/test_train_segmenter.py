"""A few training steps on a tiny set, exported and loaded back (app/learning/
train_segmenter.py). Needs the training dependencies (requirements-train.txt); marked slow:
``python -m pytest -m slow`` runs it where torch is installed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.learning.train_segmenter import TrainingRun, train
from app.perception.learned_segmentation import OnnxSegmenter

pytestmark = pytest.mark.slow


def test_a_few_steps_train_export_and_load(tmp_path):
    pytest.importorskip("torch")
    pytest.importorskip("onnx")
    run = TrainingRun(scenes=4, sim_frames=0, steps=6, batch=2, validation_scenes=2, workers=1)
    out = tmp_path / "tiny.onnx"
    record = train(run, out, cache=None)
    assert out.is_file() and record["model_bytes"] == out.stat().st_size
    assert len(record["history"]) == 1 and 0.0 <= record["validation_iou"] <= 1.0
    saved = json.loads(out.with_suffix(".training.json").read_text())
    assert saved["run"]["steps"] == 6
    prob = OnnxSegmenter(out).probability(np.zeros((100, 140, 3), np.uint8))
    assert prob.shape == (100, 140)


def test_the_same_seed_trains_the_same_model(tmp_path):
    pytest.importorskip("torch")
    run = TrainingRun(scenes=3, sim_frames=0, steps=3, batch=2, validation_scenes=1, workers=1)
    a = train(run, tmp_path / "a.onnx", cache=None)
    b = train(run, tmp_path / "b.onnx", cache=None)
    assert a["history"] == b["history"]
    assert (tmp_path / "a.onnx").read_bytes() == (tmp_path / "b.onnx").read_bytes()
