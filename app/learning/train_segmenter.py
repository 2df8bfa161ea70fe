"""Train the learned segmenter and export it to ONNX: ``python run.py train-segmenter``.

Reproducible from ``--seed``: the data are a pure function of the seed (app.learning.
segmenter_data), the crops are built in seed order, torch's generator is seeded, and training
runs in this process on a fixed number of threads. On this project's 2-core machine the default
run takes about 45 minutes: some 6 minutes for the data, the rest for the steps.

PyTorch and onnx are training-only dependencies (``requirements-train.txt``); the application
runs the exported file through onnxruntime.
"""

from __future__ import annotations

import argparse
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.learning.segmenter_data import CROP_PX, build_crops, sim_cell_crops
from app.learning.training import (
    add_common_arguments,
    cached_arrays,
    check_common_arguments,
    export_onnx,
    require_torch,
    train_steps,
    write_record,
)
from app.perception.learned_segmentation import DEFAULT_MODEL_FILE, normalise_batch

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainingRun:
    """What one training run was asked for (written beside the model)."""

    seed: int = 0
    scenes: int = 3000
    crops_per_scene: int = 2
    sim_frames: int = 48
    crops_per_sim_frame: int = 6
    validation_scenes: int = 100
    steps: int = 5000
    batch: int = 16
    learning_rate: float = 3e-3
    threads: int = 2
    workers: int = 2
    channels: tuple[int, int, int, int] = (16, 32, 48, 96)


def _augment(x: np.ndarray, y: np.ndarray, rng: np.random.Generator):
    """Flips, quarter turns, gain and offset, inversion and noise on a uint8 batch."""
    k = int(rng.integers(0, 4))
    x, y = np.rot90(x, k, axes=(1, 2)), np.rot90(y, k, axes=(1, 2))
    if rng.random() < 0.5:
        x, y = x[:, :, ::-1], y[:, :, ::-1]
    x = x.astype(np.float32)
    n = len(x)
    gain = rng.uniform(0.7, 1.3, (n, 1, 1, 1)).astype(np.float32)
    offset = rng.uniform(-25, 25, (n, 1, 1, 1)).astype(np.float32)
    x = x * gain + offset
    invert = rng.random(n) < 0.15  # white cables on black are black cables on white
    x[invert] = 255.0 - x[invert]
    sigma = rng.uniform(0, 6, (n, 1, 1, 1)).astype(np.float32)
    x = x + sigma * rng.standard_normal(x.shape, dtype=np.float32)
    return np.clip(x, 0, 255), np.ascontiguousarray(y)


def _half(mask: np.ndarray) -> np.ndarray:
    """N x S x S uint8 masks -> N x 1 x S/2 x S/2 float coverage (the network's output grid)."""
    n, s, _ = mask.shape
    return mask.reshape(n, s // 2, 2, s // 2, 2).mean(axis=(2, 4), dtype=np.float32)[:, None]


def _iou(logits: np.ndarray, target: np.ndarray) -> float:
    pred, truth = logits > 0, target >= 0.5
    union = np.logical_or(pred, truth).sum()
    return float(np.logical_and(pred, truth).sum() / max(union, 1))


def train(run: TrainingRun, out: Path, cache: Path | None = None) -> dict:
    """Build the data, train, export ``out`` (ONNX) and return the training record."""
    torch = require_torch()
    from torch.nn import functional as F  # noqa: N812

    from app.learning.segmenter_net import SegmenterNet

    torch.manual_seed(run.seed)
    torch.set_num_threads(run.threads)
    rng = np.random.default_rng(run.seed)
    t_start = time.perf_counter()

    x_train, y_train = _dataset(run, cache)
    x_val, y_val = build_crops(10_000_000 + run.seed, run.validation_scenes, 1, run.workers)
    t_data = time.perf_counter() - t_start
    logger.info(
        "data: %d training crops, %d validation crops, %.0f s", len(x_train), len(x_val), t_data
    )

    model = SegmenterNet(run.channels)

    def step_loss():
        idx = rng.integers(0, len(x_train), run.batch)
        xb, yb = _augment(x_train[idx], y_train[idx], rng)
        inputs = torch.from_numpy(normalise_batch(xb))
        target = torch.from_numpy(_half(yb))
        logits = model(inputs)
        prob = torch.sigmoid(logits)
        bce = F.binary_cross_entropy_with_logits(logits, target)
        inter = (prob * target).sum(dim=(1, 2, 3))
        dice = 1 - (2 * inter + 1) / (prob.sum(dim=(1, 2, 3)) + target.sum(dim=(1, 2, 3)) + 1)
        return bce + 0.5 * dice.mean()

    history = train_steps(
        torch,
        model,
        run,
        step_loss,
        lambda: {"val_iou": _validate(model, x_val, y_val)},
        250,
        t_start,
    )
    export_onnx(
        model,
        out,
        torch.zeros(1, 3, CROP_PX, CROP_PX),
        "image",
        {"image": {0: "n", 2: "h", 3: "w"}, "logits": {0: "n", 2: "h2", 3: "w2"}},
    )
    counts = {
        "training_crops": int(len(x_train)),
        "validation_crops": int(len(x_val)),
        "validation_iou": history[-1]["val_iou"],
    }
    return write_record(model, out, run, counts, history, t_data, t_start)


def _dataset(run: TrainingRun, cache: Path | None) -> tuple[np.ndarray, np.ndarray]:
    key = (
        f"seed{run.seed}-s{run.scenes}x{run.crops_per_scene}"
        f"-sim{run.sim_frames}x{run.crops_per_sim_frame}"
    )

    def build() -> tuple[np.ndarray, np.ndarray]:
        x, y = build_crops(run.seed * 1_000_003, run.scenes, run.crops_per_scene, run.workers)
        if run.sim_frames:
            xs, ys = sim_cell_crops(run.seed * 1_000_003, run.sim_frames, run.crops_per_sim_frame)
            x, y = np.concatenate([x, xs]), np.concatenate([y, ys])
        return x, y

    return cached_arrays(cache / f"segmenter-crops-{key}.npz" if cache else None, build)


def _validate(model, x_val: np.ndarray, y_val: np.ndarray) -> float:
    import torch

    model.eval()
    logits = []
    with torch.no_grad():
        for i in range(0, len(x_val), 32):
            xb = torch.from_numpy(normalise_batch(x_val[i : i + 32].astype(np.float32)))
            logits.append(model(xb).numpy())
    return _iou(np.concatenate(logits), _half(y_val))


def add_training_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    d = TrainingRun()
    add_common_arguments(parser, d, DEFAULT_MODEL_FILE, "runs/segmenter-data", "crop")
    parser.add_argument(
        "--sim-frames", type=int, default=d.sim_frames, help="simulated-cell frames"
    )
    return parser


def train_from_args(args: argparse.Namespace) -> int:
    check_common_arguments(args)
    run = TrainingRun(
        seed=args.seed,
        scenes=args.scenes,
        sim_frames=max(0, args.sim_frames),
        steps=args.steps,
        batch=args.batch,
        threads=args.threads,
        workers=args.workers,
        validation_scenes=max(1, args.validation_scenes),
    )
    out = Path(args.out)
    record = train(run, out, Path(args.cache) if args.cache else None)
    logger.info(
        "wrote %s (%d parameters, %.1f MB): validation IoU %.3f in %.0f s",
        out,
        record["parameters"],
        record["model_bytes"] / 1e6,
        record["validation_iou"],
        record["total_s"],
    )
    return 0
