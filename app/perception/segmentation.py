"""Cable segmentation from the image alone: polarity, cable mask and the measured cable width.

Cables are thin structures that contrast with the table but not with each other. The stage:

1. probes a downscaled grey copy: estimates the sensor noise, the table's slowly varying
   brightness, and the polarity (are cables lighter or darker than the table?) from which side
   holds the most contrast mass;
2. segments the probe with a morphological top-hat (removes everything wider than the kernel:
   table, lighting gradients, shadows, hubs) and measures the cable width from the mask as
   2 * area / perimeter;
3. resamples the image to a working scale at which cables are about
   ``working_cable_width_px`` wide, and segments again with every pixel size derived from the
   measured width: the top-hat kernel, the pre-smoothing, the local-contrast threshold (half the
   local cable contrast, never below a multiple of the noise), and the minimum component area.

An image with no structure above the noise gives an empty mask, not an error.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from app.config import SegmentationConfig
from app.perception.types import Polarity

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class CableMask:
    """The segmentation result, at the working scale."""

    mask: np.ndarray  # H_w x W_w uint8, 1 = cable
    scale: float  # working pixels per image pixel (<= 1)
    cable_width_px: float  # measured cable width, in image pixels (0 when no cable)
    polarity: Polarity
    noise: float  # sensor noise estimate, grey levels (image scale)
    contrast: float  # median cable contrast over the table, grey levels
    gray_work: np.ndarray  # working-scale grey image, float32
    # The learned segmenter's cable probability, at its network's scale (None: classical).
    probability: np.ndarray | None = None
    source: str = "classical"  # which segmenter made the mask: classical or learned
    # what the segmenters saw (cable_contrast.py): "as is", or for a coloured picture
    # "brightness" or "brightness and colour"
    picture: str = "as is"

    @classmethod
    def nothing(
        cls,
        gray_work: np.ndarray,
        scale: float,
        noise: float,
        polarity: Polarity = Polarity.LIGHT_ON_DARK,
        probability: np.ndarray | None = None,
        source: str = "classical",
    ) -> CableMask:
        """The result for an image in which no cable was found: an empty mask, width 0."""
        empty = np.zeros(gray_work.shape, np.uint8)
        return cls(empty, scale, 0.0, polarity, noise, 0.0, gray_work, probability, source)

    @property
    def width_work(self) -> float:
        """Cable width in working pixels."""
        return self.cable_width_px * self.scale

    @property
    def is_empty(self) -> bool:
        return self.cable_width_px <= 0.0

    def to_work(self, xy: np.ndarray) -> np.ndarray:
        """Image pixel coordinates -> working coordinates (pixel centres map to centres)."""
        return (np.asarray(xy, dtype=np.float64) + 0.5) * self.scale - 0.5

    def to_image(self, xy: np.ndarray) -> np.ndarray:
        """Working coordinates -> image pixel coordinates."""
        return (np.asarray(xy, dtype=np.float64) + 0.5) / self.scale - 0.5


def to_gray(rgb: np.ndarray) -> np.ndarray:
    """Luminance of an RGB uint8 image as float32."""
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)


def estimate_noise(gray: np.ndarray, tile_px: int = 128) -> float:
    """Robust sensor-noise estimate (grey levels) from the fine-scale residual.

    Measured on five native-resolution tiles (corners and centre) so that it stays cheap on 4K
    images; the median absolute residual ignores the few tiles' edges and cables.
    """
    h, w = gray.shape
    t = min(tile_px, h, w)
    origins = [(0, 0), (0, w - t), (h - t, 0), (h - t, w - t), ((h - t) // 2, (w - t) // 2)]
    tiles = [gray[y : y + t, x : x + t] for y, x in origins]
    resid = np.concatenate([(g - cv2.GaussianBlur(g, (0, 0), 1.5)).ravel() for g in tiles])
    # The residual of pure noise after this blur keeps about 0.82 of its standard deviation.
    return float(1.4826 * np.median(np.abs(resid)) / 0.82) + 1e-3


def table_background(gray: np.ndarray, window_fraction: float = 1.0 / 12.0) -> np.ndarray:
    """The table's slowly varying brightness: a median over windows of ``window_fraction`` of
    the image's long side (computed on a small copy, so it costs about a millisecond)."""
    h, w = gray.shape
    side = 7  # median window, in pixels of the small copy
    f = side / (window_fraction * max(h, w))
    # Bilinear, a sample every few pixels: the median then reads the table between the cables
    # rather than an average that smears them in.
    small = cv2.resize(
        gray, (max(8, round(w * f)), max(8, round(h * f))), interpolation=cv2.INTER_LINEAR
    )
    med = cv2.medianBlur(np.clip(small, 0, 255).astype(np.uint8), side).astype(np.float32)
    med = cv2.GaussianBlur(med, (0, 0), 1.5)
    return cv2.resize(med, (w, h), interpolation=cv2.INTER_LINEAR)


def decide_polarity(gray: np.ndarray, background: np.ndarray, noise: float) -> Polarity | None:
    """Which side of the table's brightness holds the most contrast mass; None if neither does.

    Hubs are darker than the table in both polarities, but large and of low contrast against a
    dark table; cables are many and of high contrast, so their side wins.
    """
    dev = gray - background
    thr = max(6.0 * noise, 8.0)
    light = float(dev[dev > thr].sum())
    dark = float(-dev[dev < -thr].sum())
    # Too little contrast mass for even a short cable: nothing to trace.
    min_mass = thr * 0.0005 * gray.size
    if max(light, dark) < min_mass:
        return None
    return Polarity.LIGHT_ON_DARK if light >= dark else Polarity.DARK_ON_LIGHT


def _odd(n: float) -> int:
    k = max(3, round(n))
    return k if k % 2 == 1 else k + 1


def _cable_response(gray: np.ndarray, polarity: Polarity, kernel_px: float) -> np.ndarray:
    """How much lighter (or darker, by polarity) than its surroundings a pixel is: the smaller
    of the top-hat over ``kernel_px`` and the contrast over the table's own brightness.

    The top-hat alone also answers to a strip of bare table narrower than the kernel between
    two dark things (a hub and the image border, two objects): such a strip is no lighter than
    the table, so the second term silences it."""
    g = gray if polarity is Polarity.LIGHT_ON_DARK else 255.0 - gray
    k = _odd(kernel_px)
    # A square kernel: separable, so an order of magnitude faster than a disc, and it still
    # removes every strip narrower than about k / sqrt(2) whatever its direction.
    ker = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    tophat = g - cv2.morphologyEx(g, cv2.MORPH_OPEN, ker)
    return np.minimum(tophat, g - table_background(g, window_fraction=0.25))


def _threshold(response: np.ndarray, noise: float, width: float, cfg: SegmentationConfig):
    """Half the local cable contrast; never below ``min_contrast_noise_ratio`` noise levels,
    nor below ``min_global_contrast_ratio`` of the cables' typical contrast (so that table
    texture far from any cable, where the local contrast is the texture's own, stays out)."""
    floor = cfg.min_contrast_noise_ratio * noise
    strong = response > 2.0 * floor
    if not strong.any():
        return np.zeros(response.shape, np.uint8), 0.0
    contrast = float(np.median(response[strong]))
    floor = max(floor, cfg.min_global_contrast_ratio * contrast)
    # Local cable contrast: the strongest response within ~8 widths, smoothed.
    h, w = response.shape
    f = min(1.0, 2.0 / max(width, 1.0))
    # Bilinear, as it has always been (see table_background).
    small = cv2.resize(
        response, (max(4, round(w * f)), max(4, round(h * f))), interpolation=cv2.INTER_LINEAR
    )
    k = _odd(8.0 * width * f)
    peak = cv2.dilate(small, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    peak = cv2.GaussianBlur(peak, (0, 0), k / 2.0)
    peak = cv2.resize(peak, (w, h), interpolation=cv2.INTER_LINEAR)
    thr = np.maximum(0.5 * peak, floor)
    mask = (response > thr).astype(np.uint8)
    return mask, contrast


def remove_small_components(mask: np.ndarray, width: float, cfg: SegmentationConfig) -> np.ndarray:
    """Drop components too small or too compact to be a piece of cable."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return mask
    area = stats[1:, cv2.CC_STAT_AREA].astype(np.float64)
    extent = np.hypot(stats[1:, cv2.CC_STAT_WIDTH], stats[1:, cv2.CC_STAT_HEIGHT])
    keep = (area >= cfg.min_component_area_widths2 * width * width) & (
        extent >= cfg.min_component_elongation * width
    )
    lut = np.concatenate([[0], keep.astype(np.uint8)])
    return lut[labels].astype(np.uint8)


def measure_width(mask: np.ndarray) -> float:
    """Cable width of a mask of thin strips: 2 * area / perimeter (0 for an empty mask)."""
    area = float(mask.sum())
    if area == 0:
        return 0.0
    contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    # The contour runs through the boundary pixels' centres (half a pixel inside on each side),
    # and its staircase steps overstate a smooth edge's length by about as much: no correction.
    perimeter = sum(cv2.arcLength(c, True) for c in contours)
    return 2.0 * area / max(perimeter, 1.0)


def _segment_at(gray: np.ndarray, polarity: Polarity, noise: float, width: float, cfg):
    sigma = cfg.denoise_sigma_widths * width
    g = cv2.GaussianBlur(gray, (0, 0), sigma) if sigma >= 0.3 else gray
    # Smoothing lowers the noise: sigma_after ~ sigma / (2 sqrt(pi) s) for s >= 0.5.
    noise_after = noise / max(1.0, 2.0 * np.sqrt(np.pi) * sigma)
    response = _cable_response(g, polarity, cfg.background_kernel_widths * width)
    mask, contrast = _threshold(response, noise_after, width, cfg)
    if mask.any():
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        mask = remove_small_components(mask, width, cfg)
    return mask, contrast


def shrink(image: np.ndarray, scale: float, interpolation: int = cv2.INTER_AREA) -> np.ndarray:
    """A grey or colour image shrunk by ``scale`` (<= 1; the image itself at about 1)."""
    if scale >= 0.999:
        return image
    h, w = image.shape[:2]
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    return cv2.resize(image, size, interpolation=interpolation)


# The classical segmenter has always shrunk bilinearly: its former call passed INTER_AREA in
# cv2.resize's third place, which is the output array, not the interpolation. Its thresholds
# were tuned so; changing it to INTER_AREA is a change of behaviour to measure on its own.
_CLASSICAL_SHRINK = cv2.INTER_LINEAR


def working_scale(cable_width_px: float, shape: tuple[int, ...], cfg: SegmentationConfig):
    """The scale at which cables are about ``working_cable_width_px`` wide: never above 1,
    nor so small that the image's short side drops under 64 px."""
    scale = min(1.0, cfg.working_cable_width_px / cable_width_px)
    return max(scale, 64.0 / min(shape[:2]))


def segment_cables(rgb: np.ndarray, cfg: SegmentationConfig) -> CableMask:
    """Segment the cables of an RGB uint8 image; see the module docstring for the method."""
    gray = to_gray(rgb)
    h, w = gray.shape
    noise = estimate_noise(gray)

    probe_scale = min(1.0, cfg.probe_long_side_px / max(h, w))
    probe = shrink(gray, probe_scale, _CLASSICAL_SHRINK)
    probe_bg = table_background(probe)
    polarity = decide_polarity(probe, probe_bg, estimate_noise(probe))
    width = 0.0
    if polarity is not None:
        # The width is not known yet: try kernels from thin to thick; keep the first one that
        # is comfortably wider than what it finds.
        for kernel in (min(probe.shape) / 40.0, min(probe.shape) / 15.0):
            probe_cfg_width = kernel / cfg.background_kernel_widths
            mask, _ = _segment_at(probe, polarity, estimate_noise(probe), probe_cfg_width, cfg)
            width = measure_width(mask) / probe_scale
            if mask.any() and width * probe_scale * 2.0 <= kernel:
                break
    if polarity is None or width <= 0.0:
        logger.info("no cable-like structure above the noise (%.1f grey levels)", noise)
        return CableMask.nothing(gray, 1.0, noise, polarity or Polarity.LIGHT_ON_DARK)

    scale = working_scale(width, gray.shape, cfg)
    gray_work = shrink(gray, scale, _CLASSICAL_SHRINK)
    noise_work = estimate_noise(gray_work)
    mask, contrast = _segment_at(gray_work, polarity, noise_work, width * scale, cfg)
    measured = measure_width(mask) / scale
    logger.debug(
        "segmentation: polarity %s, probe width %.1f px, working scale %.3f, width %.1f px",
        polarity.value,
        width,
        scale,
        measured,
    )
    return CableMask(
        mask=mask,
        scale=scale,
        cable_width_px=measured if mask.any() else 0.0,
        polarity=polarity,
        noise=noise,
        contrast=contrast,
        gray_work=gray_work,
    )
