"""Coloured looks made from grey renders: the colours land where the scene says."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import TraceError
from app.scenes.synthetic import cable_mask, render_scene, tier_spec
from app.scenes.tint import CABLE_LEVEL, TABLE_LEVEL, parse_colours, tint, tint_spec


def test_colours_are_read_as_cable_then_table():
    assert parse_colours("200,45,40/70,130,80") == ((200, 45, 40), (70, 130, 80))


@pytest.mark.parametrize("text", ["200,45,40", "1,2/3,4,5", "256,0,0/0,0,0", "a,b,c/1,2,3", ""])
def test_bad_colours_are_a_one_line_error(text):
    with pytest.raises(TraceError, match="CABLE/TABLE"):
        parse_colours(text)


def test_the_cables_take_the_cable_colour_and_the_table_the_table_colour():
    spec = tint_spec(tier_spec(1, 640, 360))
    assert (spec.table_level, spec.cable_level) == (TABLE_LEVEL, CABLE_LEVEL)
    scene = render_scene(spec, 3)
    image = tint(scene.image, scene.ground_truth, (200, 45, 40), (70, 130, 80))
    assert image.shape == scene.image.shape and image.dtype == np.uint8
    mask = cable_mask(scene.ground_truth) > 0
    cable = np.median(image[mask], axis=0)
    table = np.median(image[~mask], axis=0)
    assert cable[0] > cable[1] + 60 and cable[0] > cable[2] + 60  # red
    assert table[1] > table[0] + 30 and table[1] > table[2] + 30  # green
    # The grey render's shade stays: the hubs are as dark in colour as they were in grey.
    for x0, y0, x1, y1 in scene.ground_truth["hubs"]:
        hub = image[int(y0) + 2 : int(y1) - 2, int(x0) + 2 : int(x1) - 2]
        grey_hub = scene.image[int(y0) + 2 : int(y1) - 2, int(x0) + 2 : int(x1) - 2, 0]
        assert np.median(hub[..., 1]) < 130 * np.median(grey_hub) / TABLE_LEVEL + 2
        assert np.median(hub[..., 1]) < 0.5 * table[1]
