"""The learned junction guide: where a cable goes on through a crossing or a side-by-side run.

Where another cable comes near, the mask alone no longer says which branch continues the one
being traced (a mask has no "on top"). A small network reads a crop of the picture around the
trace's point, turned so that the trace heads along +x and scaled to the measured cable width,
and gives the probability of each heading towards the cable's centre ``AHEAD_WIDTHS`` ahead.

The crop (``CROP_PX`` square, ``PX_PER_WIDTH`` pixels per cable width, its centre
``CENTRE_AHEAD_WIDTHS`` ahead of the point) has three channels:

0. the grey image, the cable made the bright side, less the crop's median, over the image's
   cable contrast;
1. the cable mask;
2. the last ``HISTORY_WIDTHS`` of the trace so far, drawn half a width thick.

Everything is in cable widths, so the same crop comes from a 720p and a 4K picture of the
same scene. Training: :mod:`app.learning.train_junction`; this module only runs the exported
ONNX file through onnxruntime.
"""

from __future__ import annotations

import logging
import math
import threading
from pathlib import Path

import cv2
import numpy as np

from app.config import REPO_ROOT, TracerConfig
from app.errors import TraceError
from app.perception.onnx_session import open_session
from app.perception.types import Polarity

logger = logging.getLogger(__name__)

CROP_PX = 64
PX_PER_WIDTH = 4.0
CENTRE_AHEAD_WIDTHS = 3.0
HISTORY_WIDTHS = 8.0
AHEAD_WIDTHS = 3.0
HEADING_BINS_DEG = np.linspace(-90.0, 90.0, 25)
"""The network's outputs: headings relative to the trace's, in degrees."""

DEFAULT_MODEL_FILE = Path(__file__).resolve().parent / "models" / "junction_guide.onnx"


class JunctionModelError(TraceError):
    """The junction guide's model file is missing or is not a usable ONNX model."""


def crop_transform(point: tuple[float, float], heading: float, width: float) -> np.ndarray:
    """The 2x3 affine map from crop pixels (u along the heading, v to its left) to working
    coordinates, for cv2.warpAffine with WARP_INVERSE_MAP."""
    s = width / PX_PER_WIDTH
    hx, hy = math.cos(heading), math.sin(heading)
    nx, ny = -hy, hx
    c = 0.5 * (CROP_PX - 1)
    cx = point[0] + CENTRE_AHEAD_WIDTHS * width * hx
    cy = point[1] + CENTRE_AHEAD_WIDTHS * width * hy
    return np.array(
        [
            [hx * s, nx * s, cx - s * c * (hx + nx)],
            [hy * s, ny * s, cy - s * c * (hy + ny)],
        ],
        np.float64,
    )


def to_crop(transform: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Working coordinates -> crop pixel coordinates under ``transform``."""
    a = transform[:, :2]
    t = transform[:, 2]
    return (np.asarray(xy, np.float64).reshape(-1, 2) - t) @ np.linalg.inv(a).T


class JunctionCropper:
    """Cuts the network's input crops from one segmented image (working scale). Built once
    per image: it holds the grey image with the cable made the bright side, and the mask as
    0-255 bytes, so that each crop only warps 64 x 64 pixels."""

    def __init__(
        self,
        gray_work: np.ndarray,
        mask: np.ndarray,
        polarity: Polarity,
        contrast: float,
        width: float,
    ) -> None:
        grey = gray_work.astype(np.float32)
        self._grey = -grey if polarity == Polarity.DARK_ON_LIGHT else grey
        self._mask = (mask > 0).astype(np.uint8) * np.uint8(255)
        self._scale = 1.0 / max(float(contrast), 8.0)
        self._width = float(width)
        self._thick = max(1, int(round(0.5 * PX_PER_WIDTH)))

    def crop(self, point: tuple[float, float], heading: float, history: np.ndarray) -> np.ndarray:
        """The crop (3 x CROP_PX x CROP_PX float32) at ``point`` heading ``heading`` (radians,
        working coordinates); ``history``: the trace's points so far (k x 2, working), the
        last of them at ``point``."""
        m = crop_transform(point, heading, self._width)
        size = (CROP_PX, CROP_PX)
        flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
        grey = cv2.warpAffine(self._grey, m, size, flags=flags, borderMode=cv2.BORDER_REPLICATE)
        middle = np.partition(grey.ravel(), grey.size // 2)[grey.size // 2]
        grey = np.clip((grey - middle) * self._scale, -2.0, 3.0)
        on = cv2.warpAffine(self._mask, m, size, flags=flags, borderMode=cv2.BORDER_CONSTANT)
        trail = np.zeros(size[::-1], np.float32)
        hist = np.asarray(history, np.float64).reshape(-1, 2)
        if len(hist) >= 2:
            steps = np.linalg.norm(np.diff(hist, axis=0), axis=1)
            back = np.concatenate([[0.0], np.cumsum(steps[::-1])])[::-1]
            keep = hist[back <= HISTORY_WIDTHS * self._width]
            if len(keep) < 2:
                keep = hist[-2:]
            pts = np.round(to_crop(m, keep) * 4.0).astype(np.int32)  # 2 fractional bits
            cv2.polylines(trail, [pts], False, 1.0, self._thick, cv2.LINE_AA, shift=2)
        out = np.empty((3, CROP_PX, CROP_PX), np.float32)
        out[0] = grey
        out[1] = on * np.float32(1.0 / 255.0)
        out[2] = trail
        return out


def soft_label(relative_deg: float, sigma_deg: float = 5.0) -> np.ndarray:
    """A training target: a Gaussian over the heading bins around ``relative_deg``."""
    p = np.exp(-0.5 * ((HEADING_BINS_DEG - relative_deg) / sigma_deg) ** 2)
    return (p / p.sum()).astype(np.float32)


class JunctionModel:
    """The exported network, run by onnxruntime on the CPU, one crop at a time."""

    def __init__(self, path: Path | str = DEFAULT_MODEL_FILE, threads: int = 1) -> None:
        path = Path(path)
        self._session = open_session(path, threads, JunctionModelError, "junction guide")
        inp = self._session.get_inputs()[0]
        self._input = inp.name
        if list(inp.shape[1:]) != [3, CROP_PX, CROP_PX]:
            raise JunctionModelError(
                f"{path}: expects input {inp.shape}, not (N, 3, {CROP_PX}, {CROP_PX})"
            )

    def probabilities(self, crop: np.ndarray) -> np.ndarray:
        """Probability of each heading in HEADING_BINS_DEG for one crop."""
        logits = self._session.run(None, {self._input: crop[None]})[0][0]
        e = np.exp(logits - logits.max())
        return e / e.sum()


_LOADED: dict[Path, JunctionModel] = {}
_LOCK = threading.Lock()


def load_junction_model(cfg: TracerConfig) -> JunctionModel:
    """The configured guide, loaded once per process; a relative path starts at the repo."""
    path = Path(cfg.junction_model_file)
    path = path if path.is_absolute() else REPO_ROOT / path
    with _LOCK:
        if path not in _LOADED:
            _LOADED[path] = JunctionModel(path)
        return _LOADED[path]
