"""Training data for the junction guide (app.perception.junction_model): crops along the true
cables of random synthetic scenes, mostly where another cable comes near, each labelled with
the true heading ``AHEAD_WIDTHS`` on.

Each scene is segmented by the pipeline's own segmenter, and the crops are cut from its
working-scale grey image and mask exactly as the tracer cuts them, so that the network sees
what it will see. The trace's history in a crop is the true centreline behind the point,
shifted sideways and jittered as the tracer's own points are, so that the network learns to
go on from a slightly wrong place too.

Every scene comes from its own seed: a dataset is a pure function of (first seed, count).
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from app.config import SegmentationConfig, load_perception_config
from app.evaluation.metric import resample_polyline
from app.learning.segmenter_data import _camera_effects, random_spec, render_drawn_scene
from app.perception.junction_model import (
    AHEAD_WIDTHS,
    HEADING_BINS_DEG,
    HISTORY_WIDTHS,
    JunctionCropper,
    soft_label,
)
from app.perception.segmenters import segment

NEAR_WIDTHS = 3.0
"""A point is "near" where another cable, or another part of its own, is this close."""
NEAR_SHARE = 0.8
"""Share of the samples taken near another cable (the rest anywhere along a cable)."""
WEAKENED_SHARE = 0.6
"""Share of the scenes whose cables' rim, and separately whose shading, is drawn weaker than
the renderer's own (other renderers and cameras show less of which cable lies on top)."""
DATA_VERSION = 2
"""Changes whenever a seed's samples change (a cache of samples is kept under this)."""


def weakened_strength(rng: np.random.Generator) -> float:
    """A rim or shading strength: the renderer's own, or weaker down to none (one in three of
    the weakened ones)."""
    if rng.random() >= WEAKENED_SHARE:
        return 1.0
    return 0.0 if rng.random() < 1 / 3 else float(rng.uniform(0.0, 1.0))


def _junction_spec(rng: np.random.Generator):
    """A random spec of :func:`junction_scene`."""
    spec = random_spec(rng)
    width = int(rng.integers(1280, 1921))
    height = round(width * rng.uniform(0.5, 0.7))
    cable_w = round(math.exp(rng.uniform(math.log(6.0), math.log(14.0))), 2)
    backdrop = "cluttered" if rng.random() < 0.5 else "plain"
    return replace(
        spec,
        width=width,
        height=height,
        cable_width_px=cable_w,
        backdrop=backdrop,
        rim_strength=weakened_strength(rng),
        shading=weakened_strength(rng),
    )


def junction_scene(seed: int) -> tuple[np.ndarray, dict]:
    """One randomised scene at 1280-1920 px wide, cables 6-14 px, on a cluttered table one
    time in two, with the cables' rim and shading each weakened or gone (flat cables, no
    edge line) in three scenes of five (else as :func:`app.learning.segmenter_data.random_spec`
    draws it), and its ground truth."""
    rng = np.random.default_rng([seed, 0x3C7])
    scene, spec = render_drawn_scene(rng, seed, _junction_spec, "junction training scene")
    return _camera_effects(rng, scene.image, spec.cable_width_px), scene.ground_truth


def scene_samples(
    image: np.ndarray,
    truth: dict,
    seg_cfg: SegmentationConfig,
    rng: np.random.Generator,
    n: int,
    near_share: float = NEAR_SHARE,
) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``n`` (crop, soft label) pairs from one scene: float16 N x 3 x S x S, float32
    N x bins; ``near_share`` of them (on average) near another cable."""
    seg = segment(image, seg_cfg)
    empty = np.zeros((0, 3, 1, 1), np.float16), np.zeros((0, len(HEADING_BINS_DEG)), np.float32)
    if seg.is_empty:
        return empty
    w = seg.width_work
    spacing = 0.8 * w
    paths = []
    for cable in truth["cables"]:
        p = np.asarray(cable["path"], np.float64)
        p = resample_polyline(seg.to_work(p), step_px=spacing)
        if len(p) * spacing > 3 * (HISTORY_WIDTHS + AHEAD_WIDTHS) * w:
            paths.append(p)
    if not paths:
        return empty
    # For each point: how near the nearest other cable, or another part of its own, comes.
    owner = np.concatenate([np.full(len(p), k) for k, p in enumerate(paths)])
    index = np.concatenate([np.arange(len(p)) for p in paths])
    tree = cKDTree(np.concatenate(paths))
    candidates: list[tuple[int, int, bool]] = []
    for k, p in enumerate(paths):
        for i, hits in enumerate(tree.query_ball_point(p, NEAR_WIDTHS * w)):
            near = any(owner[j] != k or abs(index[j] - i) * spacing > 8 * w for j in hits)
            candidates.append((k, i, near))
    near_c = [c for c in candidates if c[2]]
    far_c = [c for c in candidates if not c[2]]
    cropper = JunctionCropper(seg.gray_work, seg.mask, seg.polarity, seg.contrast, w)
    crops, labels = [], []
    for _ in range(4 * n):
        if len(crops) >= n:
            break
        pool = near_c if (near_c and rng.random() < near_share) or not far_c else far_c
        k, i, _ = pool[int(rng.integers(len(pool)))]
        p = paths[k] if rng.random() < 0.5 else paths[k][::-1]
        if p is not paths[k]:
            i = len(p) - 1 - i
        back = int(HISTORY_WIDTHS * w / spacing) + 1
        ahead = int(round(AHEAD_WIDTHS * w / spacing))
        if i < 3 or i + ahead >= len(p):
            continue
        hist = p[max(0, i - back) : i + 1].copy()
        # The tracer's points: off the centreline by a slowly changing amount, and jittery.
        tangent = np.gradient(hist, axis=0)
        normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9)
        t = np.linspace(0.0, 1.0, len(hist))[:, None]
        shift = w * (rng.uniform(-0.3, 0.3) + rng.uniform(-0.2, 0.2) * t)
        shift = shift + 0.08 * w * rng.standard_normal((len(hist), 1))
        hist += normal * shift
        x, y = hist[-1]
        d = hist[-1] - hist[-2]
        heading = math.atan2(d[1], d[0]) + math.radians(rng.normal(0.0, 5.0))
        tx, ty = p[i + ahead]
        rel = math.degrees(
            (math.atan2(ty - y, tx - x) - heading + math.pi) % (2 * math.pi) - math.pi
        )
        if abs(rel) > HEADING_BINS_DEG[-1] - 2.0:
            continue
        crops.append(cropper.crop((x, y), heading, hist).astype(np.float16))
        labels.append(soft_label(rel))
    if not crops:
        return empty
    return np.stack(crops), np.stack(labels)


def _samples_of(args: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    seed, per_scene = args
    image, truth = junction_scene(seed)
    seg_cfg = load_perception_config(None).segmentation
    rng = np.random.default_rng([seed, 0x7A3])
    return scene_samples(image, truth, seg_cfg, rng, per_scene)


def build_samples(
    first_seed: int, n_scenes: int, per_scene: int, workers: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Samples of scenes ``first_seed .. first_seed + n_scenes - 1``, in seed order whatever
    ``workers`` is."""
    jobs = [(first_seed + i, per_scene) for i in range(n_scenes)]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            parts = list(pool.map(_samples_of, jobs, chunksize=4))
    else:
        parts = [_samples_of(j) for j in jobs]
    parts = [p for p in parts if len(p[0])]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
