"""The junction guide's training samples (app/learning/junction_data.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.config import load_perception_config
from app.learning.junction_data import (
    WEAKENED_SHARE,
    build_samples,
    scene_samples,
    weakened_strength,
)
from app.perception.junction_model import CROP_PX, HEADING_BINS_DEG, soft_label
from app.scenes.synthetic import render_paths
from tests.perception.conftest import hubs_for, spec


def test_samples_are_a_pure_function_of_the_seeds():
    a = build_samples(123, 1, 12)
    b = build_samples(123, 1, 12)
    assert a[0].shape[1:] == (3, CROP_PX, CROP_PX) and a[1].shape[1] == len(HEADING_BINS_DEG)
    assert len(a[0]) == 12
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_the_label_is_the_true_heading_ahead():
    """A straight cable and one crossing it at 40 degrees: the samples along the straight
    one point straight on; those along the other turn by no more than it bends."""
    w, h, cw = 960, 540, 8.0
    hubs = hubs_for(w, h, cw)
    x = np.linspace(hubs[0][2], hubs[1][0], 600)
    straight = np.stack([x, np.full_like(x, h / 2)], 1)
    slope = np.tan(np.radians(40.0))
    steep = np.stack([x, np.clip(h / 2 + (x - w / 2) * slope, 40, h - 40)], 1)
    scene = render_paths([straight, steep], spec(w, h, cw, noise_sigma=2.0), seed=3)
    cfg = load_perception_config(None).segmentation
    crops, labels = scene_samples(
        scene.image, scene.ground_truth, cfg, np.random.default_rng(0), 60, near_share=1.0
    )
    assert len(crops) >= 40
    peaks = HEADING_BINS_DEG[np.argmax(labels, axis=1)]
    # Straight cables: the true heading 3 widths on is the heading itself (within the
    # history's jitter and the 5 degree heading noise); the clipped one bends at its ends.
    assert np.mean(np.abs(peaks) <= 15.0) >= 0.8
    # Every crop shows cable in its mask channel and a trail behind the point.
    assert (crops[:, 1].astype(np.float32).sum(axis=(1, 2)) > CROP_PX).all()
    assert (crops[:, 2].astype(np.float32).sum(axis=(1, 2)) > 0).all()


def test_a_soft_label_is_a_distribution_over_the_bins():
    assert soft_label(0.0).sum() == pytest.approx(1.0)
    assert np.argmax(soft_label(-30.0)) < np.argmax(soft_label(30.0))


def test_some_scenes_draw_the_cables_with_a_weaker_rim_or_flat():
    rng = np.random.default_rng(5)
    drawn = np.array([weakened_strength(rng) for _ in range(3000)])
    assert ((drawn >= 0) & (drawn <= 1)).all()
    assert np.mean(drawn == 1.0) == pytest.approx(1 - WEAKENED_SHARE, abs=0.03)
    assert np.mean(drawn == 0.0) == pytest.approx(WEAKENED_SHARE / 3, abs=0.03)
    between = drawn[(drawn > 0) & (drawn < 1)]
    assert np.mean(between) == pytest.approx(0.5, abs=0.05)
