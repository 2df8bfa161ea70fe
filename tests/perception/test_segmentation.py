"""Cable segmentation: polarity, mask quality and the measured width, on varied pictures."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.perception.segmentation import segment_cables
from app.perception.types import Polarity
from app.scenes.synthetic import render_paths, render_scene, tier_spec
from tests.perception.conftest import spec, wave


def _true_mask(gt: dict, shape: tuple[int, int], scale: float, width: float) -> np.ndarray:
    """The true cable footprint at the working scale."""
    m = np.zeros(shape, np.uint8)
    for cable in gt["cables"]:
        p = (np.array(cable["path"]) + 0.5) * scale - 0.5
        cv2.polylines(m, [np.round(p).astype(np.int32)], False, 1, max(1, round(width * scale)))
    return m


def _coverage_and_false(seg, gt: dict) -> tuple[float, float]:
    """(share of true centreline samples on the mask, share of mask far from every cable)."""
    pts = np.concatenate([np.array(c["path"]) for c in gt["cables"]])
    work = np.round(seg.to_work(pts)).astype(int)
    h, w = seg.mask.shape
    work[:, 0] = work[:, 0].clip(0, w - 1)
    work[:, 1] = work[:, 1].clip(0, h - 1)
    coverage = float(seg.mask[work[:, 1], work[:, 0]].mean())
    near = _true_mask(gt, seg.mask.shape, seg.scale, 3.0 * gt["cable_width_px"])
    far = (seg.mask > 0) & (near == 0)
    return coverage, float(far.sum()) / max(1.0, float(seg.mask.sum()))


@pytest.mark.parametrize("polarity", [Polarity.LIGHT_ON_DARK, Polarity.DARK_ON_LIGHT])
def test_polarity_is_decided_from_the_image(cfg, polarity):
    scene = render_scene(tier_spec(2, width=960, height=540, polarity=polarity.value), seed=3)
    seg = segment_cables(scene.image, cfg.segmentation)
    assert seg.polarity is polarity
    coverage, false = _coverage_and_false(seg, scene.ground_truth)
    assert coverage > 0.97
    assert false < 0.02


@pytest.mark.parametrize(
    "look",
    [
        {"noise_sigma": 10.0},
        {"blur_sigma": 2.0},
        {"lighting_gradient": 0.6, "vignette": 0.4},
        {"texture_strength": 10.0},
        {"noise_sigma": 6.0, "blur_sigma": 1.2, "lighting_gradient": 0.4, "texture_strength": 6.0},
    ],
    ids=["noise", "blur", "uneven-light", "texture", "all"],
)
def test_mask_survives_noise_blur_light_and_texture(cfg, look):
    for polarity in ("light_on_dark", "dark_on_light"):
        s = tier_spec(3, width=960, height=540, polarity=polarity, **look)
        scene = render_scene(s, seed=11)
        seg = segment_cables(scene.image, cfg.segmentation)
        coverage, false = _coverage_and_false(seg, scene.ground_truth)
        assert coverage > 0.93, (polarity, coverage)
        assert false < 0.05, (polarity, false)


@pytest.mark.parametrize("width_px", [4.0, 7.0, 12.0, 20.0])
def test_cable_width_is_measured_from_the_mask(cfg, width_px):
    h, w = 720, 1280
    paths = [wave(100, 1180, 300, 150, 1.5), wave(100, 1180, 420, 120, 1.0, 1.0)]
    scene = render_paths(paths, spec(w, h, width_px, blur_sigma=0.5, noise_sigma=2.0), seed=2)
    seg = segment_cables(scene.image, cfg.segmentation)
    # The renderer's visible width (antialiasing and tube shading included) is the truth here:
    # measure it across the cable in the picture itself.
    visible = _visible_width(scene.image, paths[0])
    assert seg.cable_width_px == pytest.approx(visible, rel=0.15)
    # And the working scale puts cables at about the configured working width.
    assert seg.width_work == pytest.approx(
        min(visible, cfg.segmentation.working_cable_width_px), rel=0.25
    )


def _visible_width(rgb: np.ndarray, path: np.ndarray) -> float:
    """Median full width at half contrast across the cable, sampled along its path."""
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(float)
    widths = []
    for i in range(50, len(path) - 50, 40):
        t = path[i + 2] - path[i - 2]
        t /= np.linalg.norm(t)
        n = np.array([-t[1], t[0]])
        offs = np.arange(-40, 40.01, 0.25)
        pts = path[i] + offs[:, None] * n
        v = cv2.remap(
            gray.astype(np.float32),
            pts[:, 0].astype(np.float32)[None],
            pts[:, 1].astype(np.float32)[None],
            cv2.INTER_LINEAR,
        )[0]
        base, peak = np.median(v[:20]), v[len(v) // 2]
        inside = np.abs(v - base) > 0.5 * abs(peak - base)
        widths.append(inside.sum() * 0.25)
    return float(np.median(widths))


def test_the_same_picture_at_4k_gives_the_same_width_in_its_own_pixels(cfg):
    scene = render_scene(tier_spec(1, width=960, height=540), seed=5)
    small = segment_cables(scene.image, cfg.segmentation)
    big_image = cv2.resize(scene.image, (3840, 2160), interpolation=cv2.INTER_CUBIC)
    big = segment_cables(big_image, cfg.segmentation)
    assert big.cable_width_px == pytest.approx(4.0 * small.cable_width_px, rel=0.15)


@pytest.mark.parametrize(
    "image",
    [
        np.full((300, 400, 3), 90, np.uint8),
        np.random.default_rng(0).normal(100, 6, (300, 400, 3)).clip(0, 255).astype(np.uint8),
        cv2.GaussianBlur(
            np.random.default_rng(1).uniform(0, 255, (300, 400, 3)).astype(np.uint8), (0, 0), 40
        ),
    ],
    ids=["flat", "noise", "smooth-blobs"],
)
def test_a_picture_without_cables_gives_an_empty_mask(cfg, image):
    seg = segment_cables(image, cfg.segmentation)
    assert seg.is_empty or seg.mask.mean() < 0.002
