"""The learned cable segmenter: a small network run on the CPU through onnxruntime.

The network (trained by ``python run.py train-segmenter``, card in
``app/perception/models/README.md``) maps an RGB image to a cable probability per pixel. It
was trained on cables 2-12 px wide, so the image is first shrunk to at most
``learned_long_side_px`` on its long side (never enlarged), and padded to a multiple of 16.
From the probability map the stage then does what the classical one does from its top-hat
mask: measures the cable width (2 * area / perimeter), resamples to the working scale where
cables are ``working_cable_width_px`` wide, thresholds, drops components too small or too
compact to be cable, and tells the polarity (cable pixels lighter or darker than the table
around them).

A missing or unreadable model file is a :class:`ModelFileError` naming the file; nothing falls
back to the classical segmenter behind the user's back.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path

import cv2
import numpy as np

from app.config import REPO_ROOT, SegmentationConfig
from app.errors import TraceError
from app.perception.onnx_session import open_session
from app.perception.segmentation import (
    CableMask,
    estimate_noise,
    measure_width,
    remove_small_components,
    shrink,
    to_gray,
    working_scale,
)
from app.perception.types import Polarity

logger = logging.getLogger(__name__)

DEFAULT_MODEL_FILE = Path(__file__).resolve().parent / "models" / "cable_segmenter.onnx"
_MULTIPLE = 16  # the network's four stride-2 stages
_OUTPUT_STRIDE = 2  # its logits are at half the input's resolution


class ModelFileError(TraceError):
    """The learned segmenter's model file is missing or is not a usable ONNX model."""


def normalise_batch(rgb: np.ndarray) -> np.ndarray:
    """N x H x W x 3 RGB in 0..255 (any dtype) -> N x 3 x H x W float32 in [-1, 1]: the
    network's input, the same in training and inference."""
    x = np.asarray(rgb, dtype=np.float32) * np.float32(1.0 / 127.5) - np.float32(1.0)
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2))


def model_path(cfg: SegmentationConfig) -> Path:
    """The configured model file; a relative path is taken from the repository root."""
    path = Path(cfg.model_file)
    return path if path.is_absolute() else REPO_ROOT / path


class OnnxSegmenter:
    """One loaded model: RGB image -> cable probability, at the network's input scale."""

    def __init__(self, path: Path, threads: int = 1) -> None:
        self._session = open_session(path, threads, ModelFileError, "segmentation")
        inputs, outputs = self._session.get_inputs(), self._session.get_outputs()
        if len(inputs) != 1 or len(outputs) != 1 or inputs[0].shape[1] != 3:
            raise ModelFileError(f"{path}: expected one 3-channel image input and one output")
        self._input = inputs[0].name

    def probability(self, rgb: np.ndarray) -> np.ndarray:
        """H x W x 3 uint8 (already at the network's scale) -> H x W float32 probability."""
        h, w = rgb.shape[:2]
        ph, pw = -h % _MULTIPLE, -w % _MULTIPLE
        padded = cv2.copyMakeBorder(rgb, 0, ph, 0, pw, cv2.BORDER_REFLECT) if ph or pw else rgb
        (logits,) = self._session.run(None, {self._input: normalise_batch(padded[None])})
        half = logits[0, 0, : -(-h // _OUTPUT_STRIDE), : -(-w // _OUTPUT_STRIDE)]
        prob = 1.0 / (1.0 + np.exp(-np.clip(half, -30.0, 30.0)))
        return cv2.resize(prob.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)


_LOADED: dict[tuple[Path, int], OnnxSegmenter] = {}
_LOCK = threading.Lock()


def load_segmenter(cfg: SegmentationConfig) -> OnnxSegmenter:
    """The configured model, loaded once per process (and per thread count)."""
    key = (model_path(cfg), cfg.learned_threads)
    with _LOCK:
        if key not in _LOADED:
            _LOADED[key] = OnnxSegmenter(*key)
        return _LOADED[key]


def _polarity_and_contrast(gray: np.ndarray, mask: np.ndarray, width: float):
    """Cable pixels against the table within a few widths around them."""
    k = max(3, round(3.0 * width) | 1)
    ring = cv2.dilate(mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))) - mask
    inside = float(np.median(gray[mask > 0]))
    around = float(np.median(gray[ring > 0])) if ring.any() else inside
    polarity = Polarity.LIGHT_ON_DARK if inside >= around else Polarity.DARK_ON_LIGHT
    return polarity, abs(inside - around)


def segment_cables_learned(rgb: np.ndarray, cfg: SegmentationConfig) -> CableMask:
    """Segment the cables of an RGB uint8 image with the learned model (module docstring)."""
    segmenter = load_segmenter(cfg)
    gray = to_gray(rgb)
    h, w = gray.shape
    noise = estimate_noise(gray)
    net_scale = min(1.0, cfg.learned_long_side_px / max(h, w))
    prob_net = segmenter.probability(shrink(rgb, net_scale))
    mask_net = (prob_net > cfg.learned_threshold).astype(np.uint8)
    width = measure_width(mask_net) / net_scale
    if width <= 0.0:
        logger.info("the learned segmenter found no cable")
        return CableMask.nothing(gray, 1.0, noise, probability=prob_net, source="learned")

    scale = working_scale(width, gray.shape, cfg)
    gray_work = shrink(gray, scale)
    hw, ww = gray_work.shape
    prob_work = cv2.resize(prob_net, (ww, hw), interpolation=cv2.INTER_LINEAR)
    mask = (prob_work > cfg.learned_threshold).astype(np.uint8)
    mask = remove_small_components(mask, width * scale, cfg)
    measured = measure_width(mask) / scale
    if not mask.any():
        return CableMask.nothing(gray_work, scale, noise, probability=prob_net, source="learned")
    polarity, contrast = _polarity_and_contrast(gray_work, mask, width * scale)
    logger.debug(
        "learned segmentation: net scale %.3f, width %.1f px, working scale %.3f, %s",
        net_scale,
        measured,
        scale,
        polarity.value,
    )
    return CableMask(
        mask=mask,
        scale=scale,
        cable_width_px=measured,
        polarity=polarity,
        noise=noise,
        contrast=contrast,
        gray_work=gray_work,
        probability=prob_net,
        source="learned",
    )
