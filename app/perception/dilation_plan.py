"""Cluster Dilation (METHOD.md step 8) for a cluster divergence point d, in image pixels.

The open regions O near d are the connected sets of pixels farther than tau_o from every cable
(``dilation_open_widths``, never less than d_safe) and from the image border (what lies beyond
it is unseen), measured within ``dilation_window_widths`` of d. A region is room for the
gripper when alpha_min <= area <= alpha_max: smaller leaves no room, larger is bare table
around the cluster rather than a gap inside it. A region that meets the window's edge along
more than a few cable widths runs on beyond it: it is bare table too, whatever its area inside
the window (the window only cuts it). Of the regions that reach within
``dilation_search_radius_widths`` of d, the largest is taken, and the gripper goes down at
p* = argmax D_c over its part within that radius. The zone within ``hub_clearance_widths`` of a
hub or its plugs (the open fingers' reach) is never open space: fingers turning there would
hit the hub or shove cables onto its plugs. How far the gripper then opens and turns is
the skill's business; the plan carries the clearance it has at p*.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from app.config import PlanConfig
from app.perception.cable_distance import CableDistance, NoPlan

logger = logging.getLogger(__name__)

# A region that meets the window's edge along more than this many cable widths is bare table.
_OPEN_EDGE_WIDTHS = 6.0
# Width of the ring, in working pixels, along which that contact is measured.
_RING_WORK = 1.5


@dataclass(frozen=True)
class DilationPlan:
    """Where to put the closed gripper down to spread a cluster (image pixels)."""

    center_xy: tuple[float, float]  # the cluster's divergence point d
    point_xy: tuple[float, float]  # p*: the clearest point of the chosen open region
    clearance_px: float  # D_c(p*), distance from p* to the nearest cable
    region_area_px2: float  # the chosen open region's area within the window, px^2
    open_threshold_px: float  # tau_o: every point of the region is farther than this
    distance_px: float  # |p* - d|


def plan_dilation(
    point_xy: tuple[float, float], cdt: CableDistance, width_px: float, cfg: PlanConfig
) -> DilationPlan | NoPlan:
    """The Cluster Dilation for the cluster at ``point_xy``; ``width_px`` is the measured cable
    width. See the module docstring."""
    d = np.asarray(point_xy, dtype=np.float64)
    xy = (float(d[0]), float(d[1]))
    if cdt.is_empty or width_px <= 0.0:
        return NoPlan("no cable in the picture: nothing to dilate", xy)
    if not cdt.inside_image(d)[0]:
        return NoPlan("the cluster point lies outside the image", xy)
    tau_o = max(cfg.dilation_open_widths, cfg.gripper_clearance_widths) * width_px
    search = cfg.dilation_search_radius_widths * width_px
    window = cfg.dilation_window_widths * width_px
    x0, y0, x1, y1 = cdt.window(xy, window)
    dist = cdt.dist[y0:y1, x0:x1]
    gx = cdt.to_image(np.arange(x0, x1, dtype=np.float64))
    gy = cdt.to_image(np.arange(y0, y1, dtype=np.float64))
    w, h = cdt.image_size
    border = np.minimum.outer(np.minimum(gy, h - 1 - gy), np.minimum(gx, w - 1 - gx))
    reach = np.hypot(gy[:, None] - d[1], gx[None, :] - d[0])
    open_ = (dist > tau_o) & (border > tau_o) & (reach <= window)
    if cdt.hub_dist is not None:
        allowed = cdt.hub_dist[y0:y1, x0:x1] >= cfg.hub_clearance_widths * width_px
        if not np.any(open_ & allowed & (reach <= search)) and np.any(open_ & (reach <= search)):
            return NoPlan(
                f"the open space within {search:.0f} px of the cluster is too near a hub: the "
                "open fingers would reach it",
                xy,
            )
        open_ &= allowed
    n, labels, stats, _ = cv2.connectedComponentsWithStats(open_.astype(np.uint8), connectivity=8)
    near = reach <= search
    reaches = np.bincount(labels[near], minlength=n) > 0
    area = stats[:, cv2.CC_STAT_AREA] / cdt.scale**2
    # Length along which each region meets the window's edge (a ring of _RING_WORK pixels).
    ring = reach > window - _RING_WORK / cdt.scale
    edge = np.bincount(labels[ring], minlength=n) / (_RING_WORK * cdt.scale)
    lo = cfg.dilation_min_area_widths2 * width_px**2
    hi = cfg.dilation_max_area_widths2 * width_px**2
    area[edge > _OPEN_EDGE_WIDTHS * width_px] = np.inf  # runs on beyond the window
    candidates = [k for k in range(1, n) if reaches[k]]
    fitting = [k for k in candidates if lo <= area[k] <= hi]
    if not fitting:
        return NoPlan(_refusal(candidates, area, lo, hi, tau_o, search), xy)
    best = max(fitting, key=lambda k: area[k])
    score = np.where((labels == best) & near, dist, -np.inf)
    r, c = np.unravel_index(int(np.argmax(score)), score.shape)
    p = np.array([gx[c], gy[r]])
    logger.debug(
        "dilation at (%.0f, %.0f): p* (%.0f, %.0f), clearance %.1f px, region %.0f px^2",
        *xy,
        *p,
        dist[r, c],
        area[best],
    )
    return DilationPlan(
        center_xy=xy,
        point_xy=(float(p[0]), float(p[1])),
        clearance_px=float(dist[r, c]),
        region_area_px2=float(area[best]),
        open_threshold_px=tau_o,
        distance_px=float(np.linalg.norm(p - d)),
    )


def _refusal(
    candidates: list[int], area: np.ndarray, lo: float, hi: float, tau_o: float, search: float
) -> str:
    """Why none of the open regions near the cluster would do, in one line."""
    if not candidates:
        return f"no point within {search:.0f} px of the cluster is {tau_o:.0f} px from every cable"
    sizes = area[candidates]
    if sizes.max() < lo:
        return f"the open regions near the cluster are too small for the gripper ({lo:.0f} px^2)"
    if sizes.min() > hi:
        return f"the only open space near the cluster is bare table (over {hi:.0f} px^2)"
    return (
        f"the open regions near the cluster are too small for the gripper ({lo:.0f} px^2) "
        f"or bare table (over {hi:.0f} px^2)"
    )
