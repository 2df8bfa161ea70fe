"""Tests of the learned segmenter's training data (app/learning/segmenter_data.py)."""

from __future__ import annotations

import numpy as np

from app.learning.segmenter_data import CROP_PX, build_crops, random_spec, training_scene


def test_a_training_scene_is_a_pure_function_of_its_seed():
    a, b = training_scene(12), training_scene(12)
    assert np.array_equal(a.image, b.image) and np.array_equal(a.mask, b.mask)
    assert not np.array_equal(a.image, training_scene(13).image)


def test_the_mask_labels_the_cables_and_matches_the_image():
    for seed in range(6):
        s = training_scene(seed)
        assert s.image.shape[:2] == s.mask.shape and s.image.dtype == np.uint8
        share = s.mask.mean()
        assert set(np.unique(s.mask)) <= {0, 1}
        assert 0.005 < share < 0.4  # cables, not the whole picture nor nothing


def test_the_specs_vary_what_a_real_bench_varies():
    rng = np.random.default_rng(0)
    specs = [random_spec(rng) for _ in range(200)]
    widths = [s.cable_width_px for s in specs]
    assert min(widths) < 3.0 and max(widths) > 9.0
    assert {s.polarity for s in specs} == {"light_on_dark", "dark_on_light"}
    assert {s.backdrop for s in specs} == {"plain", "cluttered"}
    assert {s.curve_style for s in specs} == {"smooth", "wild"}
    assert any(s.cable_level is not None and 90 <= s.cable_level <= 170 for s in specs)  # grey
    assert {s.n_hubs for s in specs} >= {0, 2, 4}


def test_crops_come_in_seed_order_whatever_the_worker_count():
    x1, y1 = build_crops(500, 3, per_scene=2, workers=1)
    x2, y2 = build_crops(500, 3, per_scene=2, workers=2)
    assert x1.shape == (6, CROP_PX, CROP_PX, 3) and y1.shape == (6, CROP_PX, CROP_PX)
    assert np.array_equal(x1, x2) and np.array_equal(y1, y2)
    assert y1[::2].mean() > 0.02  # every other crop is centred on a cable
