"""Coloured cables on coloured tables: the grey image the segmenters see, and the traces."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import score_scene
from app.perception.cable_contrast import contrast_image
from app.perception.pipeline import perceive
from app.scenes.synthetic import cable_mask, render_scene, tier_spec
from app.scenes.tint import tint, tint_spec

#: (cable colour, table colour), RGB: each pair differs more in colour than in brightness,
#: or is a saturated colour the learned segmenter never saw as cable.
LOOKS = {
    "red on a green mat": ((200, 45, 40), (70, 130, 80)),
    "blue on grey": ((40, 70, 190), (95, 95, 95)),
    "orange on blue": ((230, 120, 30), (40, 70, 140)),
    "yellow on grey": ((220, 200, 40), (110, 110, 110)),
}


def _grey_scene(tier: int, seed: int):
    return render_scene(tint_spec(tier_spec(tier, 1920, 1080)), seed)


def _tinted(scene, cable_rgb, table_rgb) -> np.ndarray:
    return tint(scene.image, scene.ground_truth, cable_rgb, table_rgb)


def _percent(scene, image, cfg) -> float:
    gt = SceneGroundTruth.from_dict(scene.ground_truth)
    return score_scene(gt, [c.path for c in perceive(image, cfg).cables]).percent_correct


def test_a_grey_picture_goes_to_the_segmenters_as_it_is(cfg):
    scene = _grey_scene(2, 51)
    seg_cfg = cfg.segmentation
    out = contrast_image(scene.image, seg_cfg)
    assert out.made == "as is" and out.rgb is scene.image
    assert out.colour_share < 0.1 and out.brightness_share > 0.9
    assert out.table_colour_share < 0.05


def test_coloured_stickers_on_a_busy_table_leave_the_picture_as_it_is(cfg):
    """The learned segmenter tells clutter by its colour too: grey cables among coloured
    stickers and prints keep their colours."""
    seg_cfg = cfg.segmentation
    for polarity in ("light_on_dark", "dark_on_light"):
        spec = tier_spec(3, 1920, 1080, backdrop="cluttered", polarity=polarity)
        image = render_scene(spec, 702).image
        out = contrast_image(image, seg_cfg)
        assert out.made == "as is", polarity


def test_dark_cables_on_a_coloured_table_give_the_segmenters_its_brightness(cfg):
    """Black cables on light wood are grey things, but dark on a coloured table, where the
    network misses them: both segmenters get the brightness."""
    scene = _grey_scene(2, 51)
    out = contrast_image(_tinted(scene, (30, 30, 30), (190, 150, 105)), cfg.segmentation)
    assert out.made == "brightness" and out.table_colour_share > 0.15
    assert out.colour_share < cfg.segmentation.min_colour_share
    grey = out.rgb
    assert np.array_equal(grey[..., 0], grey[..., 1]) and np.array_equal(grey[..., 0], grey[..., 2])
    # Light cables on the same table the network finds, helped by the clutter's colour.
    light = _tinted(scene, (225, 225, 225), (190, 150, 105))
    assert contrast_image(light, cfg.segmentation).made == "as is"


def test_dark_cables_on_a_wooden_table_are_traced_like_on_a_grey_one(cfg):
    """Before the grey picture these three scenes on wood scored 8-42% (the learned mask,
    taken by auto, missed most of the cables), against 70-93% on a grey table as bright."""
    on_grey, on_wood = [], []
    for seed in (53, 54, 55):
        scene = _grey_scene(1, seed)
        on_grey.append(_percent(scene, _tinted(scene, (30, 30, 30), (156, 156, 156)), cfg))
        on_wood.append(_percent(scene, _tinted(scene, (30, 30, 30), (190, 150, 105)), cfg))
    assert np.mean(on_grey) > 70.0
    assert min(on_wood) > 50.0 and np.mean(on_wood) > np.mean(on_grey) - 12.0, (on_wood, on_grey)


def test_cables_that_differ_only_in_colour_stand_out_in_the_grey_image(cfg):
    scene = _grey_scene(1, 52)
    image = _tinted(scene, (40, 70, 190), (95, 95, 95))  # about the same brightness
    mask = cable_mask(scene.ground_truth) > 0
    table = ~cv2.dilate(mask.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    luma = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32)
    seg_cfg = cfg.segmentation
    out = contrast_image(image, seg_cfg)
    assert out.made == "brightness and colour"
    grey = out.rgb[..., 0].astype(np.float32)
    assert abs(np.median(luma[mask]) - np.median(luma[table])) < 25.0
    assert abs(np.median(grey[mask]) - np.median(grey[table])) > 50.0


@pytest.mark.parametrize("look", list(LOOKS), ids=[k.replace(" ", "-") for k in LOOKS])
def test_coloured_cables_are_traced_like_grey_ones(cfg, look):
    """Each look was 0% before the grey picture (the learned segmenter found no cable, and
    auto took its empty mask); now about as the same scenes in grey (three scenes: one scene
    alone moves by tens of points with any change: docs/MEASUREMENTS.md, "One push re-draws")."""
    grey, coloured = [], []
    for seed in (53, 54, 55):
        scene = _grey_scene(1, seed)
        grey.append(_percent(scene, scene.image, cfg))
        coloured.append(_percent(scene, _tinted(scene, *LOOKS[look]), cfg))
    assert np.mean(grey) > 85.0
    assert min(coloured) > 40.0 and np.mean(coloured) > np.mean(grey) - 12.0, (coloured, grey)
