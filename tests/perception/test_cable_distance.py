"""The Cable Distance Transform and its ridges: distances in image pixels that agree with an
independent exact distance transform, ridges midway between cables, and empty masks; the
hubs' keep-out zone."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from app.perception.cable_distance import cable_distance, with_hub_distance
from app.perception.segmentation import segment_cables
from app.perception.types import Connector, Hub
from app.scenes.synthetic import render_paths
from tests.perception.conftest import spec


def _horizontal(x0: float, x1: float, y: float) -> np.ndarray:
    x = np.linspace(x0, x1, 400)
    return np.stack([x, np.full_like(x, y)], axis=1)


def _segmented(paths, w: int, h: int, cw: float, cfg, seed: int = 0, **look):
    scene = render_paths(paths, spec(w, h, cw, **look), seed=seed)
    seg = segment_cables(scene.image, cfg.segmentation)
    return seg, cable_distance(seg, (w, h))


def _independent(seg) -> np.ndarray:
    """Exact Euclidean distance to the mask (scipy), in image pixels, on the working grid."""
    return ndimage.distance_transform_edt(seg.mask == 0) / seg.scale


@pytest.mark.parametrize(
    ("w", "h", "cw", "polarity"),
    [
        (960, 540, 6.0, "light_on_dark"),
        (1280, 720, 12.0, "dark_on_light"),
        (640, 480, 4.0, "light_on_dark"),
    ],
)
def test_distances_are_image_pixels_and_agree_with_an_exact_transform(cfg, w, h, cw, polarity):
    seg, cdt = _segmented([_horizontal(40, w - 40, h / 2)], w, h, cw, cfg, polarity=polarity)
    assert cdt.scale == pytest.approx(seg.scale) and not cdt.is_empty
    exact = _independent(seg)
    np.testing.assert_allclose(cdt.dist, exact, atol=1e-3)
    # Off the cable, D_c grows one image pixel per pixel moved away from it.
    for dy in (40.0, 80.0):
        far, farther = cdt.at((w / 2, h / 2 - dy)), cdt.at((w / 2, h / 2 - dy - 20.0))
        assert farther - far == pytest.approx(20.0, abs=1.0)
        # Measured from the cable's edge: the distance from the centreline less half a width.
        assert far == pytest.approx(dy - seg.cable_width_px / 2, abs=0.25 * seg.cable_width_px)
    assert cdt.at((w / 2, h / 2)) == 0.0
    # sample() and at() agree, and bilinear reads match the exact transform between pixels.
    pts = np.array([[w / 3 + 0.37, h / 3 + 0.61], [w / 5 + 0.5, h - 30.25]])
    q = seg.to_work(pts)
    ref = ndimage.map_coordinates(exact, [q[:, 1], q[:, 0]], order=1)
    np.testing.assert_allclose(cdt.sample(pts), ref, atol=1e-3)
    assert cdt.at(pts[0]) == pytest.approx(ref[0], abs=1e-3)


def test_ridge_between_two_parallel_cables_lies_midway(cfg):
    w, h, cw = 960, 540, 6.0
    seg, cdt = _segmented(
        [_horizontal(40, w - 40, 200), _horizontal(40, w - 40, 320)], w, h, cw, cfg
    )
    window = cdt.ridge_mask((w / 2, 260.0), 150.0, cfg.plans)
    pts = window.points()
    assert len(pts)
    # The window covers the square of half-side 150 px, not the image.
    assert window.mask.shape[0] == pytest.approx(300 * seg.scale, abs=3)
    assert window.mask.shape[1] == pytest.approx(300 * seg.scale, abs=3)
    assert np.abs(pts - (w / 2, 260.0)).max() <= 150.0 + 1.0 / seg.scale
    between = (pts[:, 1] > 200) & (pts[:, 1] < 320)
    # The ridge between the cables is the midline, and it runs along the whole window.
    mid = pts[between]
    assert np.abs(mid[:, 1] - 260.0).max() < 2.0 * seg.cable_width_px
    assert np.ptp(mid[:, 0]) > 250.0
    # No ridge pixel lies on a cable.
    assert (cdt.sample(pts) > 0).all()


def test_whole_image_ridges_agree_with_the_window_away_from_its_border(cfg):
    w, h, cw = 960, 540, 6.0
    paths = [_horizontal(40, w - 40, 200), _horizontal(40, w - 40, 320)]
    seg, cdt = _segmented(paths, w, h, cw, cfg)
    full = cdt.ridge_image(cfg.plans)
    assert full.mask.shape == seg.mask.shape and (full.x0, full.y0) == (0, 0)
    pts = full.points()
    mid = pts[(pts[:, 1] > 200) & (pts[:, 1] < 320) & (np.abs(pts[:, 0] - w / 2) < 300)]
    assert np.abs(mid[:, 1] - 260.0).max() < 2.0 * seg.cable_width_px
    # No false ridge along the image border (the filter's padding continues D_c's slope).
    assert not (pts[:, 1] < 8).any() and not (pts[:, 1] > h - 9).any()


def test_an_empty_mask_gives_an_empty_transform_not_an_error(cfg):
    w, h = 640, 480
    blank = np.full((h, w, 3), 90, np.uint8)
    seg = segment_cables(blank, cfg.segmentation)
    cdt = cable_distance(seg, (w, h))
    assert cdt.is_empty
    assert cdt.at((10.0, 10.0)) == np.inf
    assert not cdt.ridge_mask((w / 2, h / 2), 100.0, cfg.plans).mask.any()
    assert not cdt.ridge_image(cfg.plans).mask.any()


def test_a_window_off_the_image_is_empty(cfg):
    w, h = 640, 480
    seg, cdt = _segmented([_horizontal(40, w - 40, h / 2)], w, h, 6.0, cfg)
    window = cdt.ridge_mask((-500.0, -500.0), 50.0, cfg.plans)
    assert window.mask.size == 0 and len(window.points()) == 0
    corner = cdt.ridge_mask((0.0, 0.0), 60.0, cfg.plans)
    assert (corner.x0, corner.y0) == (0, 0) and corner.mask.shape[0] <= 60 * seg.scale + 3


@pytest.mark.parametrize(("w", "h", "cw"), [(960, 540, 6.0), (1920, 1080, 12.0)])
def test_the_distance_to_hubs_and_their_plugs(cfg, w, h, cw):
    _, cdt = _segmented([_horizontal(0.3 * w, 0.9 * w, h / 2)], w, h, cw, cfg)
    hub = Hub(0, np.array([[50, 200], [150, 200], [150, 300], [50, 300]], float), 60.0)
    plug = Connector(0, (150.0, 250.0), 0.0, 0, 1.0, exit_xy=(180.0, 250.0))
    free_end = Connector(1, (0.9 * w, h / 2), np.pi, None, 1.0)  # not a hub's: no obstacle
    assert with_hub_distance(cdt, [], [plug]).hub_dist is None
    near = with_hub_distance(cdt, [hub], [plug, free_end])
    assert near.dist is cdt.dist  # D_c itself is untouched
    points = np.array([(100, 250), (100, 170), (185, 220), (215, 250)])
    expected = [0.0, 30.0, np.hypot(5, 30), 35.0]
    grid = 1.0 / cdt.scale  # the map is on the working grid
    np.testing.assert_allclose(near.hub_distance(points), expected, atol=1.5 * grid)
    assert near.hub_distance(np.array([free_end.xy]))[0] > 0.5 * w
    assert np.isinf(cdt.hub_distance(points)).all()
