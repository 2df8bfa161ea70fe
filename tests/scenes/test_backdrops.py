"""Tests of the cluttered tables under the synthetic scenes (app/scenes/backdrops.py)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.scenes.backdrops import cluttered_backdrop
from app.scenes.synthetic import SceneError, cable_mask, render_scene, tier_spec


def _scene(backdrop: str, seed: int = 21, **kw):
    return render_scene(tier_spec(2, 960, 540, backdrop=backdrop, **kw), seed)


def test_a_cluttered_table_keeps_the_plain_scenes_cables():
    plain, cluttered = _scene("plain"), _scene("cluttered")
    assert cluttered.ground_truth == plain.ground_truth
    assert not np.array_equal(cluttered.image, plain.image)


def test_the_clutter_lies_off_the_cables_and_the_cables_stay_on_top():
    plain, cluttered = _scene("plain"), _scene("cluttered")
    mask = cable_mask(plain.ground_truth)
    core = cv2.erode(mask, np.ones((3, 3), np.uint8)) > 0
    far = cv2.dilate(mask, np.ones((15, 15), np.uint8)) == 0
    diff = np.abs(plain.image.astype(int) - cluttered.image.astype(int)).max(axis=2)
    # The table changes a lot; the cables' own pixels only by noise and light.
    assert np.median(diff[far]) > 3 * np.median(diff[core])


def test_the_same_seed_draws_the_same_clutter():
    a, b = _scene("cluttered", seed=4), _scene("cluttered", seed=4)
    assert np.array_equal(a.image, b.image)
    assert not np.array_equal(a.image, _scene("cluttered", seed=5).image)


def test_clutter_has_colour_and_structure_a_plain_table_has_not():
    rng = np.random.default_rng(3)
    stats = []
    for _ in range(6):
        bd = cluttered_backdrop(rng, 270, 480, table=50.0, cable_w=5.0, cable_level=220.0)
        assert bd.lum.shape == (270, 480) and bd.tint.shape == (270, 480, 3)
        assert bd.lum.min() >= 0 and bd.lum.max() <= 255
        stats.append((bd.lum.std(), np.abs(bd.tint - 1).max()))
    assert max(s[0] for s in stats) > 10  # sheets, patches and prints
    assert max(s[1] for s in stats) > 0.1  # coloured patches


def test_an_unknown_backdrop_is_refused():
    with pytest.raises(SceneError, match="backdrop"):
        tier_spec(1, backdrop="marble")


def test_the_cable_mask_covers_the_drawn_cables():
    spec = tier_spec(1, 960, 540, table_level=40, cable_level=220, noise_sigma=0.0)
    scene = render_scene(spec, 8)
    mask = cable_mask(scene.ground_truth) > 0
    grey = cv2.cvtColor(scene.image, cv2.COLOR_RGB2GRAY)
    hubs = np.zeros_like(mask)
    for x0, y0, x1, y1 in scene.ground_truth["hubs"]:
        hubs[y0 : y1 + 1, x0 : x1 + 1] = True
    bright = (grey > 130) & ~hubs
    assert (bright & mask).sum() / bright.sum() > 0.9  # the bright pixels are labelled
    assert (mask & (grey > 130)).sum() / mask.sum() > 0.8  # and the label is mostly bright
