"""Train the junction guide and export it to ONNX: ``python run.py train-junction``.

Reproducible from ``--seed``: the samples are a pure function of the seed
(app.learning.junction_data), built in seed order, torch's generator is seeded, and training
runs in this process on a fixed number of threads. PyTorch and onnx are training-only
dependencies (``requirements-train.txt``); the application runs the exported file through
onnxruntime.
"""

from __future__ import annotations

import argparse
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.learning.junction_data import DATA_VERSION, build_samples
from app.learning.training import (
    add_common_arguments,
    cached_arrays,
    check_common_arguments,
    export_onnx,
    require_torch,
    train_steps,
    write_record,
)
from app.perception.junction_model import CROP_PX, DEFAULT_MODEL_FILE, HEADING_BINS_DEG

logger = logging.getLogger(__name__)

VALIDATION_FIRST_SEED = 20_000_000
"""Validation scenes start here (training scenes start at ``seed * 1_000_003``)."""


@dataclass(frozen=True)
class JunctionTrainingRun:
    """What one training run was asked for (written beside the model)."""

    seed: int = 0
    scenes: int = 720
    samples_per_scene: int = 250
    validation_scenes: int = 30
    steps: int = 6000
    batch: int = 64
    learning_rate: float = 2e-3
    threads: int = 2
    workers: int = 2
    channels: tuple[int, int, int, int] = (16, 32, 48, 64)


def augment(x: np.ndarray, y: np.ndarray, rng: np.random.Generator):
    """Mirror images across the heading (and their labels), grey gain, offset and noise."""
    x = x.astype(np.float32)
    y = y.copy()
    flip = rng.random(len(x)) < 0.5
    x[flip] = x[flip, :, ::-1, :]
    y[flip] = y[flip, ::-1]
    n = len(x)
    gain = rng.uniform(0.6, 1.4, (n, 1, 1)).astype(np.float32)
    offset = rng.uniform(-0.3, 0.3, (n, 1, 1)).astype(np.float32)
    sigma = rng.uniform(0.0, 0.3, (n, 1, 1)).astype(np.float32)
    noise = sigma * rng.standard_normal((n, CROP_PX, CROP_PX), dtype=np.float32)
    x[:, 0] = np.clip(x[:, 0] * gain + offset + noise, -2.0, 3.0)
    return np.ascontiguousarray(x), np.ascontiguousarray(y)


def heading_errors_deg(logits: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Per sample: |chosen heading - true heading|, the chosen one being the top bin."""
    return np.abs(HEADING_BINS_DEG[np.argmax(logits, 1)] - HEADING_BINS_DEG[np.argmax(labels, 1)])


def train(run: JunctionTrainingRun, out: Path, cache: Path | None = None) -> dict:
    """Build the data, train, export ``out`` (ONNX) and return the training record."""
    torch = require_torch()
    from torch.nn import functional as F  # noqa: N812

    from app.learning.junction_net import JunctionNet

    torch.manual_seed(run.seed)
    torch.set_num_threads(run.threads)
    rng = np.random.default_rng(run.seed)
    t_start = time.perf_counter()
    x_train, y_train = _dataset(run, cache)
    x_val, y_val = build_samples(
        VALIDATION_FIRST_SEED + run.seed, run.validation_scenes, 100, run.workers
    )
    t_data = time.perf_counter() - t_start
    logger.info(
        "data: %d training, %d validation samples, %.0f s", len(x_train), len(x_val), t_data
    )

    model = JunctionNet(run.channels)

    def step_loss():
        idx = rng.integers(0, len(x_train), run.batch)
        xb, yb = augment(x_train[idx], y_train[idx], rng)
        logits = model(torch.from_numpy(xb))
        return -(torch.from_numpy(yb) * F.log_softmax(logits, dim=1)).sum(dim=1).mean()

    def validate() -> dict:
        err = heading_errors_deg(_predict(model, x_val), y_val)
        return {"val_within_10deg": float(np.mean(err <= 10.0))}

    history = train_steps(torch, model, run, step_loss, validate, 500, t_start)
    export_onnx(
        model,
        out,
        torch.zeros(1, 3, CROP_PX, CROP_PX),
        "crop",
        {"crop": {0: "n"}, "logits": {0: "n"}},
    )
    counts = {
        "data_version": DATA_VERSION,
        "training_samples": int(len(x_train)),
        "validation_samples": int(len(x_val)),
        "validation_within_10deg": history[-1]["val_within_10deg"],
    }
    return write_record(model, out, run, counts, history, t_data, t_start)


def _dataset(run: JunctionTrainingRun, cache: Path | None) -> tuple[np.ndarray, np.ndarray]:
    key = f"v{DATA_VERSION}-seed{run.seed}-s{run.scenes}x{run.samples_per_scene}"
    return cached_arrays(
        cache / f"junction-samples-{key}.npz" if cache else None,
        lambda: build_samples(run.seed * 1_000_003, run.scenes, run.samples_per_scene, run.workers),
    )


def _predict(model, x: np.ndarray) -> np.ndarray:
    import torch

    model.eval()
    out = []
    with torch.no_grad():
        for i in range(0, len(x), 256):
            out.append(model(torch.from_numpy(x[i : i + 256].astype(np.float32))).numpy())
    return np.concatenate(out)


def add_training_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    add_common_arguments(
        parser, JunctionTrainingRun(), DEFAULT_MODEL_FILE, "runs/junction-data", "sample"
    )
    return parser


def train_from_args(args: argparse.Namespace) -> int:
    check_common_arguments(args)
    run = JunctionTrainingRun(
        seed=args.seed,
        scenes=args.scenes,
        steps=args.steps,
        batch=args.batch,
        threads=args.threads,
        workers=args.workers,
        validation_scenes=max(1, args.validation_scenes),
    )
    out = Path(args.out)
    record = train(run, out, Path(args.cache) if args.cache else None)
    logger.info(
        "wrote %s (%d parameters, %.2f MB): validation within 10 deg %.3f in %.0f s",
        out,
        record["parameters"],
        record["model_bytes"] / 1e6,
        record["validation_within_10deg"],
        record["total_s"],
    )
    return 0
