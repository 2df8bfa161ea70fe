"""The Cable Distance Transform (CDT), its ridges, and the refusal both motion plans share
(METHOD.md step 8).

D_c(p) is the distance from p to the nearest cable pixel of the segmentation mask. It is
computed once per image at the segmentation's working scale (cables about six pixels wide) and
stored in image pixels, so that every caller speaks image pixels. Its ridges, the places
equidistant from two or more cables, are the safest paths for a gripper; they are found with
the Frangi vesselness of D_c (bright ridges, Hessian eigenvalues; skimage's filter also
answers on the straight valleys of D_c along the cables, which are masked out).

The ridge filter runs on a window around one point in the normal path (a push plan needs the
ridges near its divergence point only), and on a grid coarser than the working one: its step is
two thirds of the smallest filter scale. D_c is 1-Lipschitz, so a ridge narrower than a filter
scale carries nothing the filter could see anyway. The whole-image version is for debug output.

A planner that finds no safe motion returns :class:`NoPlan` with a one-line reason, never None.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np
from skimage.filters import frangi

from app.config import PlanConfig
from app.perception.segmentation import CableMask
from app.perception.types import Connector, Hub

# The Frangi grid step is the smallest filter scale over this (never finer than the working grid).
_GRID_PER_SIGMA = 1.5
# The window is padded by this many of the largest scale so that its border does not show.
_PAD_SIGMAS = 3.0


@dataclass(frozen=True)
class NoPlan:
    """No safe motion exists for the point at ``xy`` (image pixels); ``reason`` says why, in
    one line a user can read."""

    reason: str
    xy: tuple[float, float]


@dataclass(frozen=True)
class RidgeWindow:
    """The ridge set R (vesselness above tau_r) over a window of the working grid.

    ``mask[r, c]`` is working pixel ``(x0 + c, y0 + r)``; use :meth:`points` for image pixels.
    """

    mask: np.ndarray  # h x w bool
    x0: int  # working-grid column of mask[:, 0]
    y0: int  # working-grid row of mask[0, :]
    scale: float  # working pixels per image pixel

    def points(self) -> np.ndarray:
        """The ridge pixels as (N, 2) image coordinates [x, y]."""
        rows, cols = np.nonzero(self.mask)
        work = np.stack([cols + self.x0, rows + self.y0], axis=1).astype(np.float64)
        return (work + 0.5) / self.scale - 0.5


@dataclass(frozen=True)
class CableDistance:
    """D_c on the working grid of the segmentation, in image pixels.

    ``dist`` is +inf everywhere when the mask holds no cable. Coordinates in and distances out
    are image pixels; the working grid maps as in :class:`CableMask` (pixel centres to centres).
    """

    dist: np.ndarray  # H_w x W_w float32: distance to the nearest cable pixel, image pixels
    scale: float  # working pixels per image pixel
    width_work: float  # cable width in working pixels (0 when there is no cable)
    image_size: tuple[int, int]  # (width, height) of the image, pixels
    # H_w x W_w float32: distance to the nearest hub or hub connector's plug, image pixels
    # (None: no hub in the picture)
    hub_dist: np.ndarray | None = None

    def hub_distance(self, xy: np.ndarray) -> np.ndarray:
        """For each point (N, 2) in image pixels: its distance to the nearest hub or plug,
        bilinear as :meth:`sample` (+inf when there is no hub)."""
        p = self.to_work(np.atleast_2d(xy))
        if self.hub_dist is None:
            return np.full(len(p), np.inf)
        return _bilinear(self.hub_dist, p)

    @property
    def is_empty(self) -> bool:
        """No cable in the mask (``dist`` is +inf everywhere)."""
        return self.width_work <= 0.0

    def to_work(self, xy: np.ndarray) -> np.ndarray:
        """Image pixel coordinates -> working coordinates."""
        return (np.asarray(xy, dtype=np.float64) + 0.5) * self.scale - 0.5

    def to_image(self, xy: np.ndarray) -> np.ndarray:
        """Working coordinates -> image pixel coordinates."""
        return (np.asarray(xy, dtype=np.float64) + 0.5) / self.scale - 0.5

    def inside_image(self, xy: np.ndarray) -> np.ndarray:
        """For each point (N, 2) in image pixels: does it lie within the picture?"""
        p = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        w, h = self.image_size
        return (p[:, 0] >= 0) & (p[:, 1] >= 0) & (p[:, 0] <= w - 1) & (p[:, 1] <= h - 1)

    def border_distance(self, xy: np.ndarray) -> np.ndarray:
        """For each point (N, 2) in image pixels: distance to the nearest image border."""
        p = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        w, h = self.image_size
        return np.minimum.reduce([p[:, 0], p[:, 1], w - 1 - p[:, 0], h - 1 - p[:, 1]])

    def sample(self, xy: np.ndarray) -> np.ndarray:
        """D_c at each point (N, 2) in image pixels, bilinear; points off the grid read the
        nearest grid value. +inf everywhere when there is no cable."""
        p = self.to_work(np.atleast_2d(xy))
        if self.is_empty:
            return np.full(len(p), np.inf)
        return _bilinear(self.dist, p)

    def at(self, xy: tuple[float, float] | np.ndarray) -> float:
        """D_c at one point in image pixels (bilinear), in image pixels."""
        return float(self.sample(np.asarray(xy, dtype=np.float64).reshape(1, 2))[0])

    def window(self, center_xy: tuple[float, float], radius_px: float) -> tuple[int, int, int, int]:
        """Working-grid box ``[x0, y0, x1, y1)`` holding the disc of ``radius_px`` (image
        pixels) around ``center_xy``, cut to the grid; empty when the disc misses the grid."""
        c = self.to_work(np.asarray(center_xy, dtype=np.float64))
        r = radius_px * self.scale
        h, w = self.dist.shape
        x0, y0 = max(0, int(np.floor(c[0] - r))), max(0, int(np.floor(c[1] - r)))
        x1, y1 = min(w, int(np.ceil(c[0] + r)) + 1), min(h, int(np.ceil(c[1] + r)) + 1)
        return x0, y0, max(x0, x1), max(y0, y1)

    def ridge_mask(
        self, center_xy: tuple[float, float], radius_px: float, cfg: PlanConfig
    ) -> RidgeWindow:
        """The ridge set R over the square window of half-side ``radius_px`` (image pixels)
        around ``center_xy``: Frangi vesselness of D_c, normalised by the window's maximum,
        above ``cfg.ridge_threshold``."""
        x0, y0, x1, y1 = self.window(center_xy, radius_px)
        if self.is_empty or x1 <= x0 or y1 <= y0:
            return RidgeWindow(np.zeros((y1 - y0, x1 - x0), bool), x0, y0, self.scale)
        sigmas = self._sigmas_work(cfg)
        pad = int(np.ceil(_PAD_SIGMAS * sigmas[-1]))
        h, w = self.dist.shape
        px0, py0 = max(0, x0 - pad), max(0, y0 - pad)
        px1, py1 = min(w, x1 + pad), min(h, y1 + pad)
        # Beyond the grid's border, the padding continues D_c's slope (odd reflection): an even
        # one would put a false ridge along the image border.
        missing = ((pad - (y0 - py0), pad - (py1 - y1)), (pad - (x0 - px0), pad - (px1 - x1)))
        padded = np.pad(self.dist[py0:py1, px0:px1], missing, mode="reflect", reflect_type="odd")
        v = _vesselness(padded, sigmas)[pad:-pad, pad:-pad]
        return RidgeWindow(_threshold(v, cfg.ridge_threshold), x0, y0, self.scale)

    def ridge_image(self, cfg: PlanConfig) -> RidgeWindow:
        """The ridge set over the whole image (for ``--debug`` output; slow on big images)."""
        if self.is_empty:
            return RidgeWindow(np.zeros(self.dist.shape, bool), 0, 0, self.scale)
        sigmas = self._sigmas_work(cfg)
        pad = int(np.ceil(_PAD_SIGMAS * sigmas[-1]))
        padded = np.pad(self.dist, pad, mode="reflect", reflect_type="odd")
        v = _vesselness(padded, sigmas)[pad:-pad, pad:-pad]
        return RidgeWindow(_threshold(v, cfg.ridge_threshold), 0, 0, self.scale)

    def _sigmas_work(self, cfg: PlanConfig) -> np.ndarray:
        lo, hi = sorted((cfg.ridge_sigma_min_widths, cfg.ridge_sigma_max_widths))
        return np.linspace(lo, hi, cfg.ridge_sigma_count) * self.width_work


def cable_distance(seg: CableMask, image_size: tuple[int, int]) -> CableDistance:
    """D_c of a segmentation; ``image_size`` is the image's (width, height) in pixels."""
    mask = seg.mask
    if seg.is_empty or not mask.any():
        dist = np.full(mask.shape, np.inf, np.float32)
        return CableDistance(dist, seg.scale, 0.0, image_size)
    free = (mask == 0).astype(np.uint8)
    dist = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    dist /= np.float32(seg.scale)
    return CableDistance(dist, seg.scale, seg.width_work, image_size)


def _bilinear(grid: np.ndarray, work_xy: np.ndarray) -> np.ndarray:
    """``grid`` at each point (N, 2) in working coordinates, bilinear; points off the grid
    read the nearest grid value."""
    h, w = grid.shape
    x = np.clip(work_xy[:, 0], 0.0, w - 1.0)
    y = np.clip(work_xy[:, 1], 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.intp), max(w - 2, 0))
    y0 = np.minimum(np.floor(y).astype(np.intp), max(h - 2, 0))
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = x - x0, y - y0
    top = grid[y0, x0] * (1 - fx) + grid[y0, x1] * fx
    bottom = grid[y1, x0] * (1 - fx) + grid[y1, x1] * fx
    return (top * (1 - fy) + bottom * fy).astype(np.float64)


def with_hub_distance(
    cdt: CableDistance, hubs: Sequence[Hub], connectors: Sequence[Connector]
) -> CableDistance:
    """``cdt`` with the distance to the hubs and their connectors' plugs (from where a cable
    enters its hub to where it leaves the plug), which the plans keep the gripper away from.
    Unchanged when there is no hub."""
    if not hubs:
        return cdt
    h, w = cdt.dist.shape
    solid = np.zeros((h, w), np.uint8)
    for hub in hubs:
        corners = np.rint(cdt.to_work(hub.corners)).astype(np.int32)
        cv2.fillPoly(solid, [corners.reshape(-1, 1, 2)], 1)
    for c in connectors:
        if c.hub is None:
            continue
        a = np.rint(cdt.to_work(np.asarray(c.xy))).astype(int)
        b = np.rint(cdt.to_work(np.asarray(c.exit_xy if c.exit_xy is not None else c.xy)))
        cv2.line(solid, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, 1)
    if not solid.any():
        return cdt
    away = cv2.distanceTransform((solid == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return replace(cdt, hub_dist=away / np.float32(cdt.scale))


def _vesselness(dist: np.ndarray, sigmas_work: np.ndarray) -> np.ndarray:
    """Frangi vesselness of bright ridges of ``dist``, on a coarser grid when the scales allow,
    returned on the grid of ``dist``."""
    h, w = dist.shape
    step = max(1.0, float(sigmas_work[0]) / _GRID_PER_SIGMA)
    gw, gh = max(3, round(w / step)), max(3, round(h / step))
    coarse = dist if step == 1.0 else cv2.resize(dist, (gw, gh), interpolation=cv2.INTER_AREA)
    fy, fx = coarse.shape[0] / h, coarse.shape[1] / w
    coarse = coarse.astype(np.float32)
    v = np.zeros(coarse.shape, np.float32)
    for s in sigmas_work:
        sigma = float(s) * 0.5 * (fx + fy)
        response = frangi(coarse, sigmas=[sigma], black_ridges=False, mode="nearest")
        # skimage's filter also answers on straight valleys (the cables, where D_c is 0): keep
        # only the bright side, where D_c's Laplacian at this scale is negative.
        smooth = cv2.GaussianBlur(coarse, (0, 0), sigma)
        bright = cv2.Laplacian(smooth, cv2.CV_32F, borderType=cv2.BORDER_REPLICATE) < 0
        v = np.maximum(v, np.where(bright, response, 0.0).astype(np.float32))
    if v.shape != dist.shape:
        v = cv2.resize(v.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    return v


def _threshold(v: np.ndarray, tau: float) -> np.ndarray:
    """Vesselness over its maximum, above ``tau``; empty when there is no ridge at all."""
    top = float(v.max()) if v.size else 0.0
    if not np.isfinite(top) or top <= 0.0:
        return np.zeros(v.shape, bool)
    return v / top > tau
