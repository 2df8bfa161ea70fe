"""What the two trainers (train_segmenter, train_junction) share: PyTorch on demand, the
learning-rate schedule, the ONNX export and the training record written beside the model.

PyTorch is a training-only dependency (requirements-train.txt): it is imported here only when
a training run starts, and its absence is one clear error.
"""

from __future__ import annotations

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
