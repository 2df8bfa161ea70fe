"""A few training steps of the junction guide on a tiny set, exported and loaded back
(app/learning/train_junction.py). Needs the training dependencies (requirements-train.txt);
marked slow: ``python -m pytest -m slow`` runs it where torch is installed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.learning.train_junction import JunctionTrainingRun, train
from app.perception.junction_model import CROP_PX, HEADING_BINS_DEG, JunctionModel

pytestmark = pytest.mark.slow


def _tiny() -> JunctionTrainingRun:
    return JunctionTrainingRun(
        scenes=2, samples_per_scene=16, steps=3, batch=4, validation_scenes=1, workers=1
    )


def test_a_few_steps_train_export_and_load(tmp_path):
    pytest.importorskip("torch")
    pytest.importorskip("onnx")
    out = tmp_path / "tiny.onnx"
    record = train(_tiny(), out, cache=None)
    assert out.is_file() and record["model_bytes"] == out.stat().st_size
    assert len(record["history"]) == 1 and 0.0 <= record["validation_within_10deg"] <= 1.0
    saved = json.loads(out.with_suffix(".training.json").read_text())
    assert saved["run"]["steps"] == 3
    p = JunctionModel(out).probabilities(np.zeros((3, CROP_PX, CROP_PX), np.float32))
    assert p.shape == HEADING_BINS_DEG.shape and p.sum() == pytest.approx(1.0, abs=1e-5)


def test_the_same_seed_trains_the_same_model(tmp_path):
    pytest.importorskip("torch")
    a = train(_tiny(), tmp_path / "a.onnx", cache=None)
    b = train(_tiny(), tmp_path / "b.onnx", cache=None)
    assert a["history"] == b["history"]
    assert (tmp_path / "a.onnx").read_bytes() == (tmp_path / "b.onnx").read_bytes()
