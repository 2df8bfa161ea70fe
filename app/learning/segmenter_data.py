"""Training data for the learned segmenter: random scenes from the project's own renderers,
with their cable masks, under heavy domain randomisation (numpy and OpenCV only).

Every scene is drawn from its own seed, so a dataset is a pure function of (first seed, count).
The randomisation, per scene:

* geometry: tier 1-4, smooth or wild cables, 0/2/4 hubs, image 400-800 px wide, cables
  2-12 px wide (log-uniform), so that the network sees cables at many scales;
* appearance: white, black and grey cables on dark, light and mid tables; a cluttered table
  (:mod:`app.scenes.backdrops`: wood, prints, paper, coloured patches, thin lines, blobs,
  shadows) four times in five, a plain or textured one otherwise;
* camera: noise, blur, uneven light and vignette in the renderer, then glare, a gamma curve,
  grey-only images and JPEG artefacts on top.

The simulated cell's camera frames are added by :func:`sim_cell_samples` (pybullet, slower).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace

import cv2
import numpy as np

from app.scenes.synthetic import SceneError, cable_mask, render_scene, tier_spec

CROP_PX = 256
"""Side of the square training crops (a multiple of 16, as the network needs)."""


@dataclass(frozen=True)
class LabelledImage:
    """An RGB uint8 image and its cable mask (uint8, 1 = cable or plug)."""

    image: np.ndarray
    mask: np.ndarray


def random_spec(rng: np.random.Generator):
    """A random scene spec for training (see the module docstring)."""
    width = int(rng.integers(400, 801))
    height = max(CROP_PX, round(width * rng.uniform(0.5, 0.8)))
    tier = int(rng.integers(1, 5))
    cable_w = math.exp(rng.uniform(math.log(2.0), math.log(12.0)))
    cable_w = round(min(cable_w, 0.045 * min(width, height)), 2)
    overrides: dict = {
        "cable_width_px": cable_w,
        "curve_style": "wild" if rng.random() < 0.5 else "smooth",
        "n_hubs": int(rng.choice([0, 2, 2, 4])),
        "noise_sigma": float(rng.uniform(0.0, 8.0)),
        "blur_sigma": float(rng.uniform(0.0, 1.5)),
        "lighting_gradient": float(rng.uniform(0.0, 0.6)),
        "vignette": float(rng.uniform(0.0, 0.5)),
        "shadow": bool(rng.random() < 0.7),
        "backdrop": "cluttered" if rng.random() < 0.8 else "plain",
        "texture_strength": float(rng.uniform(0.0, 12.0)) if rng.random() < 0.5 else 0.0,
    }
    style = rng.random()
    if style < 0.55:
        overrides["polarity"] = "light_on_dark"
    elif style < 0.85:
        overrides["polarity"] = "dark_on_light"
    else:  # grey cables on a dark or a light table
        cable = float(rng.uniform(95.0, 165.0))
        dark_table = rng.random() < 0.5
        table = float(rng.uniform(10.0, 55.0) if dark_table else rng.uniform(200.0, 245.0))
        overrides["polarity"] = "light_on_dark" if dark_table else "dark_on_light"
        overrides["cable_level"], overrides["table_level"] = round(cable), round(table)
    return replace(tier_spec(tier, width, height), **overrides)


def _camera_effects(rng: np.random.Generator, image: np.ndarray, cable_w: float) -> np.ndarray:
    """Glare, a gamma curve, grey-only output and JPEG artefacts, each at random."""
    out = image.astype(np.float32)
    h, w = out.shape[:2]
    for _ in range(rng.integers(0, 3)):
        glare = np.zeros((h, w), np.float32)
        c = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        r = rng.uniform(3.0, 20.0) * cable_w
        axes = (max(1, round(r)), max(1, round(r * rng.uniform(0.3, 1.0))))
        cv2.ellipse(glare, c, axes, rng.uniform(0, 180), 0, 360, 1.0, -1)
        glare = cv2.GaussianBlur(glare, (0, 0), 0.5 * r)
        out += rng.uniform(30.0, 140.0) * glare[..., None]
    gamma = math.exp(rng.uniform(math.log(0.6), math.log(1.6)))
    out = 255.0 * (np.clip(out, 0, 255) / 255.0) ** gamma
    image = np.clip(out + 0.5, 0, 255).astype(np.uint8)
    if rng.random() < 0.3:
        grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        image = np.repeat(grey[..., None], 3, axis=2)
    if rng.random() < 0.4:
        quality = int(rng.integers(35, 96))
        ok, buf = cv2.imencode(".jpg", image[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
        if ok:
            image = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1].copy()
    return image


def render_drawn_scene(rng: np.random.Generator, seed: int, draw_spec, what: str):
    """The scene of the first spec ``draw_spec(rng)`` draws that can be laid out (some random
    combinations cannot: up to 20 draws), rendered from ``seed``, and that spec; else a
    SceneError naming ``what``."""
    for _ in range(20):
        spec = draw_spec(rng)
        try:
            return render_scene(spec, seed), spec
        except SceneError:
            continue
    raise SceneError(f"no {what} could be laid out from seed {seed}")


def training_scene(seed: int) -> LabelledImage:
    """One randomised synthetic scene and its mask, all from ``seed``."""
    rng = np.random.default_rng([seed, 0x5E6])
    scene, spec = render_drawn_scene(rng, seed, random_spec, "training scene")
    mask = cable_mask(scene.ground_truth)
    image = _camera_effects(rng, scene.image, spec.cable_width_px)
    return LabelledImage(image=image, mask=mask)


def random_crops(
    sample: LabelledImage, rng: np.random.Generator, n: int, side: int = CROP_PX
) -> Iterator[LabelledImage]:
    """``n`` square crops of ``side`` px; at least half of them centred on a cable pixel."""
    img, mask = sample.image, sample.mask
    h, w = mask.shape
    if h < side or w < side:
        py, px = max(0, side - h), max(0, side - w)
        img = cv2.copyMakeBorder(img, 0, py, 0, px, cv2.BORDER_REFLECT)
        mask = cv2.copyMakeBorder(mask, 0, py, 0, px, cv2.BORDER_REFLECT)
        h, w = mask.shape
    ys, xs = np.nonzero(mask)
    for k in range(n):
        if k % 2 == 0 and len(ys):
            i = rng.integers(0, len(ys))
            y0 = int(np.clip(ys[i] - side // 2, 0, h - side))
            x0 = int(np.clip(xs[i] - side // 2, 0, w - side))
        else:
            y0, x0 = int(rng.integers(0, h - side + 1)), int(rng.integers(0, w - side + 1))
        yield LabelledImage(
            image=img[y0 : y0 + side, x0 : x0 + side].copy(),
            mask=mask[y0 : y0 + side, x0 : x0 + side].copy(),
        )


def _scene_crops(args: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    seed, per_scene = args
    rng = np.random.default_rng([seed, 0xC0F])
    crops = list(random_crops(training_scene(seed), rng, per_scene))
    return np.stack([c.image for c in crops]), np.stack([c.mask for c in crops])


def build_crops(
    first_seed: int, n_scenes: int, per_scene: int = 2, workers: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Crops of scenes ``first_seed .. first_seed + n_scenes - 1``: (N x S x S x 3 uint8
    images, N x S x S uint8 masks), in seed order whatever ``workers`` is."""
    jobs = [(first_seed + i, per_scene) for i in range(n_scenes)]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            parts = list(pool.map(_scene_crops, jobs, chunksize=8))
    else:
        parts = [_scene_crops(j) for j in jobs]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def sim_cell_crops(first_seed: int, n_frames: int, per_frame: int) -> tuple[np.ndarray, np.ndarray]:
    """Crops of simulated-cell camera frames (tiers 1-4 in turn, no foreground objects, so the
    whole of every cable is in view), each frame shrunk by a random factor of 0.35-0.8 and put
    through the same camera effects as the synthetic scenes."""
    from app.sim.sim_scene import render_sim_scene  # pybullet: only when asked for

    images, masks = [], []
    for i in range(n_frames):
        seed = first_seed + i
        rng = np.random.default_rng([seed, 0x51A])
        frame, truth = render_sim_scene(1 + i % 4, seed, "none")
        factor = rng.uniform(0.35, 0.8)
        h, w = frame.shape[:2]
        size = (round(w * factor), round(h * factor))
        small = cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
        cover = cv2.resize(cable_mask(truth).astype(np.float32), size, interpolation=cv2.INTER_AREA)
        width = float(truth["cable_width_px"]) * factor
        sample = LabelledImage(_camera_effects(rng, small, width), (cover >= 0.5).astype(np.uint8))
        for crop in random_crops(sample, rng, per_frame):
            images.append(crop.image)
            masks.append(crop.mask)
    return np.stack(images), np.stack(masks)
