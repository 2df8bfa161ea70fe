"""What the two trainers (train_segmenter, train_junction) share: PyTorch on demand, the
cached training arrays, the optimiser and its schedule with the loop of steps, the ONNX export
and the training record written beside the model.

PyTorch is a training-only dependency (requirements-train.txt): it is imported here only when
a training run starts, and its absence is one clear error.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from app.errors import TraceError

logger = logging.getLogger(__name__)


def require_torch():
    """The torch module, or a TraceError that says how to install it."""
    try:
        import torch
    except ImportError as exc:
        raise TraceError(
            "training needs PyTorch: pip install -r requirements-train.txt "
            f"(torch==2.13.0 and onnx); {exc}"
        ) from exc
    return torch


def warm_cosine_schedule(torch, optimiser, steps: int):
    """A linear warm-up over the first twentieth of ``steps``, then a cosine decay to zero."""
    warm = max(1, steps // 20)
    return torch.optim.lr_scheduler.LambdaLR(
        optimiser,
        lambda s: min(1.0, (s + 1) / warm) * 0.5 * (1.0 + math.cos(math.pi * s / steps)),
    )


def cached_arrays(
    path: Path | None, build: Callable[[], tuple[np.ndarray, np.ndarray]]
) -> tuple[np.ndarray, np.ndarray]:
    """The (x, y) arrays kept in ``path`` (an .npz file), else ``build()``'s, then kept there
    (no cache when ``path`` is None)."""
    if path is not None and path.is_file():
        with np.load(path) as data:
            return data["x"], data["y"]
    x, y = build()
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, x=x, y=y)
    return x, y


def train_steps(
    torch,
    model,
    run,
    step_loss: Callable[[], object],
    validate: Callable[[], dict],
    every: int,
    t_start: float,
) -> list[dict]:
    """``run.steps`` steps of AdamW (``run.learning_rate``, weight decay 1e-4) under
    :func:`warm_cosine_schedule`, each on the loss tensor ``step_loss()`` gives. Every
    ``every`` steps and at the last, ``validate()``'s figures are logged and added to the
    history (with the step and its loss), and the model is put back in training mode. Returns
    the history."""
    opt = torch.optim.AdamW(model.parameters(), lr=run.learning_rate, weight_decay=1e-4)
    sched = warm_cosine_schedule(torch, opt, run.steps)
    history: list[dict] = []
    model.train()
    for step in range(1, run.steps + 1):
        loss = step_loss()
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        if step % every == 0 or step == run.steps:
            figures = validate()
            history.append({"step": step, "loss": loss.item(), **figures})
            shown = ", ".join(f"{k} {v:.3f}" for k, v in figures.items())
            logger.info(
                "step %d/%d: loss %.4f, %s, %.0f s",
                step,
                run.steps,
                loss.item(),
                shown,
                time.perf_counter() - t_start,
            )
            model.train()
    return history


def export_onnx(model, out: Path, example, input_name: str, dynamic_axes: dict) -> None:
    """Export ``model`` (evaluation mode) to ``out``: ONNX opset 17, the legacy exporter,
    one input and one output named ``logits``."""
    import torch

    model.eval()
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.onnx.export(
        model,
        example,
        str(out),
        input_names=[input_name],
        output_names=["logits"],
        dynamic_axes=dynamic_axes,
        opset_version=17,
        dynamo=False,
    )


def write_record(
    model, out: Path, run, counts: dict, history: list, t_data: float, t_start: float
) -> dict:
    """The training record (the run's settings, ``counts``, the validation history, times,
    the file's size), written as ``out`` with the suffix ``.training.json``, and returned."""
    record = {
        "run": asdict(run),
        "parameters": int(sum(p.numel() for p in model.parameters())),
        **counts,
        "history": history,
        "data_s": round(t_data, 1),
        "total_s": round(time.perf_counter() - t_start, 1),
        "model_bytes": out.stat().st_size,
    }
    out.with_suffix(".training.json").write_text(json.dumps(record, indent=1), encoding="utf-8")
    return record


def add_common_arguments(
    parser: argparse.ArgumentParser, defaults, model_file: Path, cache: str, what: str
) -> None:
    """The options both trainers take, with ``defaults`` (a training-run dataclass) as their
    defaults; ``cache``: the default cache folder of ``what`` (crops, samples)."""
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument("--scenes", type=int, default=defaults.scenes, help="synthetic scenes")
    parser.add_argument("--steps", type=int, default=defaults.steps)
    parser.add_argument("--batch", type=int, default=defaults.batch)
    parser.add_argument("--threads", type=int, default=defaults.threads, help="torch threads")
    parser.add_argument("--workers", type=int, default=defaults.workers, help="data processes")
    parser.add_argument("--validation-scenes", type=int, default=defaults.validation_scenes)
    parser.add_argument("--out", default=str(model_file), help="the ONNX file to write")
    parser.add_argument("--cache", default=cache, help=f"{what} cache folder ('' = none)")


def check_common_arguments(args: argparse.Namespace) -> None:
    """Counts that must be positive, refused in one line."""
    if min(args.scenes, args.steps, args.batch, args.threads, args.workers) < 1:
        raise TraceError("--scenes, --steps, --batch, --threads and --workers must be >= 1")
