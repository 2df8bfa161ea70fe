"""The segmentation stage: the configured segmenter, classical or learned, behind one call.

``segmentation.segmenter`` in the perception config picks it:

* ``classical``: the top-hat and local-threshold segmenter (app/perception/segmentation.py);
* ``learned``: the ONNX network (app/perception/learned_segmentation.py);
* ``auto``: both, and the classical mask unless a share of it larger than
  ``auto_max_foreign_share`` lies off the learned mask (farther than a cable width from it).
  On a plain table the classical mask, drawn at the image's own
  resolution and tuned with the rest of the pipeline, holds nothing the network does not also
  call cable (a share of 0.000 on every generated plain scene, either polarity); clutter
  (prints, paper, stickers, thin lines) enters the classical mask and not the learned one
  (shares of 0.07-0.82).

Before either runs, a coloured picture may be turned grey for both
(:mod:`app.perception.cable_contrast`); the mask records how (``CableMask.picture``).

The learned and auto segmenters need the model file: a missing or broken one is an error that
names the file, never a quiet switch to the classical segmenter.
"""

from __future__ import annotations

import dataclasses
import logging

import cv2
import numpy as np

from app.config import SegmentationConfig
from app.perception.cable_contrast import contrast_image
from app.perception.learned_segmentation import segment_cables_learned
from app.perception.segmentation import CableMask, segment_cables

logger = logging.getLogger(__name__)


def segment(rgb: np.ndarray, cfg: SegmentationConfig) -> CableMask:
    """Segment the cables of an RGB uint8 image with the configured segmenter, on the image's
    brightness or, for cables that differ from the table by their colour, on that colour
    difference (:mod:`app.perception.cable_contrast`)."""
    seen = contrast_image(rgb, cfg)
    return dataclasses.replace(_segment(seen.rgb, cfg), picture=seen.made)


def _segment(rgb: np.ndarray, cfg: SegmentationConfig) -> CableMask:
    """The configured segmenter's mask of ``rgb`` (the picture the segmenters see)."""
    if cfg.segmenter == "classical":
        return segment_cables(rgb, cfg)
    learned = segment_cables_learned(rgb, cfg)
    if cfg.segmenter == "learned":
        return learned
    classical = segment_cables(rgb, cfg)
    foreign = foreign_share(classical, learned)
    chosen = learned if foreign > cfg.auto_max_foreign_share else classical
    logger.info(
        "auto segmenter: %.3f of the classical mask lies off the learned one: the %s mask",
        foreign,
        chosen.source,
    )
    return dataclasses.replace(chosen, probability=learned.probability)


def foreign_share(classical: CableMask, learned: CableMask) -> float:
    """The share of the classical mask farther than one cable width from the learned mask,
    at the learned mask's working scale (0 when the classical mask is empty, 1 when only the
    learned one is)."""
    if classical.is_empty:
        return 0.0
    if learned.is_empty:
        return 1.0
    h, w = learned.mask.shape
    other = classical.mask
    if other.shape != (h, w):
        other = cv2.resize(other, (w, h), interpolation=cv2.INTER_NEAREST)
    k = max(3, round(2.0 * learned.width_work) | 1)
    near = cv2.dilate(learned.mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    return float((other & (1 - near)).sum() / max(int(other.sum()), 1))
