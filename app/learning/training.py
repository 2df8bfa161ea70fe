"""What the two trainers (train_segmenter, train_junction) share: PyTorch on demand, the
learning-rate schedule, the ONNX export and the training record written beside the model.

PyTorch is a training-only dependency (requirements-train.txt): it is imported here only when
a training run starts, and its absence is one clear error.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict
from pathlib import Path

from app.errors import TraceError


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
