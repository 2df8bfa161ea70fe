"""Opening an exported network for the CPU: one onnxruntime session, its errors one line.

Used by the learned segmenter and the junction guide, each with its own error class.
"""

from __future__ import annotations

from pathlib import Path

from app.errors import TraceError


def open_session(path: Path, threads: int, error: type[TraceError], what: str):
    """An onnxruntime InferenceSession of ``path`` on ``threads`` CPU threads. A missing file
    or one onnxruntime cannot load raises ``error``, naming the file (``what`` says whose)."""
    import onnxruntime as ort

    if not path.is_file():
        raise error(f"{path}: {what} model file not found")
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    try:
        return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own types for unusable files
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise error(f"{path}: not a usable ONNX model ({first[:160]})") from exc
