"""The image the segmenters see: the picture as it is, or, for coloured cables, a grey one.

Both segmenters read grey levels where cables meet table, and the learned one was trained on
white, grey and black cables, with coloured stickers and tape as clutter: it takes coloured
cables for clutter, and ``auto`` then trusts its empty mask. Cables that stand out from the
table by their colour more than by their brightness (red cables on a green cutting mat) are
faint in the brightness for the classical one too. The stage:

1. probes a shrunk copy: the table's colour under each pixel is a per-channel median over a
   window wider than a cable, and the thin things on it (cables, and clutter) are the pixels
   that differ most from it, the top ``_THIN_SHARE`` by colour distance;
2. measures their difference from the table: the share of it that is colour (each
   difference less its grey part, over the whole) and the share that is brightness (in grey
   levels, a grey difference c counts c in both);
3. where they are grey things (colour share below ``min_colour_share``: white or black
   cables, among coloured clutter too), the picture goes on as it is, untouched, unless they
   are darker than a coloured table (its typical colour more than ``min_table_colour_share``
   colour, wood or a green mat: the network misses dark cables there, while on a coloured
   table light ones it finds, helped by the clutter's colour); otherwise the segmenters see
   a grey picture in all three channels: the brightness, plus, for coloured cables whose
   brightness is less than ``min_brightness_share`` of their difference, each pixel's colour
   difference from the table's typical colour along the thin things' main colour axis
   (turned to darken what brightness darkens), in grey levels.

Only the image is read. The hubs stay dark: they are dark in brightness.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np

from app.config import SegmentationConfig

logger = logging.getLogger(__name__)

#: Brightness weights of R, G, B (the same as OpenCV's RGB -> grey).
_LUMA = np.array([0.299, 0.587, 0.114], np.float32)
#: The probe's long side (px) and its median window (px): about 4 cable widths of a cable
#: 0.5-1 % of the picture wide.
_PROBE_LONG_SIDE = 480
_WINDOW_PX = 9
#: The share of the probe's pixels taken as the thin things on the table.
_THIN_SHARE = 0.03
#: Colour differences below this (grey levels) are noise, not thin things.
_MIN_DIFFERENCE = 6.0


@dataclass(frozen=True)
class ContrastImage:
    """The image the segmenters see, and how it was made."""

    rgb: np.ndarray  # H x W x 3 uint8: the input, or a grey image in all three channels
    made: str  # "as is", "brightness" or "brightness and colour"
    brightness_share: float  # of the thin things' difference from the table (1: all)
    colour_share: float  # of the same, the part that is not grey (0: grey things)
    table_colour_share: float  # of the table's typical colour, the part that is not grey


@dataclass(frozen=True)
class _ThinThings:
    """What the thin things on the table (cables, and clutter) differ from it by."""

    brightness_share: float  # median |brightness difference| / median colour distance
    colour_share: float  # median share of each difference's norm that is not grey
    axis: np.ndarray  # unit RGB axis of their difference with the grey taken out
    darker: bool  # most of them are darker than the table


def _thin_things(diff: np.ndarray) -> _ThinThings | None:
    """How the thin things differ from the table, or None when nothing stands out.
    ``diff``: N x 3 colour differences from the table."""
    dist = np.linalg.norm(diff, axis=1) / math.sqrt(3.0)  # a grey difference c counts c
    cut = max(float(np.quantile(dist, 1.0 - _THIN_SHARE)), _MIN_DIFFERENCE)
    is_thin = dist >= cut
    thin = diff[is_thin]
    if len(thin) < 20:
        return None
    luma = thin @ _LUMA
    brightness = float(np.median(np.abs(luma)) / max(float(np.median(dist[is_thin])), 1e-6))
    # Each difference less its grey part (its mean over R, G, B).
    chroma = thin - thin.mean(axis=1, keepdims=True)
    colour = float(
        np.median(np.linalg.norm(chroma, axis=1) / np.maximum(np.linalg.norm(thin, axis=1), 1e-6))
    )
    _, _, vt = np.linalg.svd(chroma, full_matrices=False)
    axis = vt[0].astype(np.float32)
    # Turned so that it darkens what brightness darkens (and lightens what it lightens).
    if float(np.median((chroma @ axis) * np.sign(luma))) < 0.0:
        axis = -axis
    return _ThinThings(min(brightness, 1.0), colour, axis, float(np.median(luma)) < 0.0)


def _table_colour_share(reference: np.ndarray) -> float:
    """How coloured the table is: its typical colour's part that is not grey, over the whole."""
    return float(
        np.linalg.norm(reference - reference.mean()) / max(float(np.linalg.norm(reference)), 1.0)
    )


def contrast_image(rgb: np.ndarray, cfg: SegmentationConfig) -> ContrastImage:
    """The image for the segmenters (see the module docstring)."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or not cfg.grey_for_colour:
        return ContrastImage(rgb, "as is", 1.0, 0.0, 0.0)
    h, w = rgb.shape[:2]
    scale = min(1.0, _PROBE_LONG_SIDE / max(h, w))
    size = (max(8, round(w * scale)), max(8, round(h * scale)))
    probe = cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)
    table = cv2.medianBlur(probe, _WINDOW_PX)
    reference = np.median(probe.reshape(-1, 3), axis=0).astype(np.float32)
    table_share = _table_colour_share(reference)
    thin = _thin_things((probe.astype(np.float32) - table.astype(np.float32)).reshape(-1, 3))
    brightness = 1.0 if thin is None else thin.brightness_share
    colour = 0.0 if thin is None else thin.colour_share
    coloured_cables = thin is not None and colour >= cfg.min_colour_share
    # Dark cables on a coloured table: the network misses most of them. Light ones it finds,
    # and there the clutter's colour helps it (measured: docs/MEASUREMENTS.md, "Coloured cables").
    dark_on_coloured = (
        thin is not None and thin.darker and table_share >= cfg.min_table_colour_share
    )
    if not coloured_cables and not dark_on_coloured:
        # Grey things (or nothing), light ones on any table and dark ones on a grey table:
        # the image as it is, clutter's colour and all.
        return ContrastImage(rgb, "as is", brightness, colour, table_share)
    grey = rgb.astype(np.float32) @ _LUMA
    made = "brightness"
    if coloured_cables and brightness < cfg.min_brightness_share:
        # Brightness plus the colour difference from the table's typical colour along the
        # axis, in grey levels (c along a unit axis is c / sqrt(3), as for a grey difference).
        grey += (rgb.astype(np.float32) - reference) @ thin.axis / math.sqrt(3.0)
        made = "brightness and colour"
    grey8 = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    logger.info(
        "a coloured picture (the table %.2f colour; the cables' difference from it %.2f colour, "
        "%.2f brightness): segmenting the %s",
        table_share,
        colour,
        brightness,
        made,
    )
    return ContrastImage(
        np.repeat(grey8[:, :, None], 3, axis=2), made, brightness, colour, table_share
    )
