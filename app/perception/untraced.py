"""Untraced cable: the stretches of cable in the picture that no trace runs along.

Every cable is traced from both of its ends, so in a complete answer every stretch of the cable
mask lies on some trace. A stretch that no trace covers is cable the answer does not explain: a
cable whose connectors were not found, a loop that both traces of its cable cut across, a branch
that every trace passing it went by. It is read from the mask's skeleton (the centre lines of
the cable pixels, at the segmentation's working scale): skeleton pixels farther than
``cover_widths`` from every trace, away from the hubs and the connectors (within
``hub_margin_widths`` the skeleton runs into plugs and hubs, not along a cable), in connected
stretches at least ``min_stretch_widths`` long (shorter ones are the spurs a skeleton grows where
cables cross or touch). ``share`` is their length over that of the whole skeleton outside the
hubs and connectors: 0 when the traces explain all the cable in the picture.

Lengths are skeleton pixels counted at the working scale and brought to image pixels (a
diagonal run counts a little short). The measure reads only the image's mask and the traces.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from skimage.morphology import skeletonize

from app.config import UntracedConfig
from app.perception.connectors import component_pixels, hub_label_image
from app.perception.segmentation import CableMask
from app.perception.types import Connector, Hub, Trace


@dataclass(frozen=True)
class UntracedCable:
    """The cable no trace covers (image pixels)."""

    # each stretch's skeleton pixels, (N, 2) image pixels, not in path order
    stretches: tuple[np.ndarray, ...]
    length_px: float  # all stretches together
    share: float  # of the skeleton's length outside the hubs and connectors, 0..1


#: Nothing untraced (also the answer for an image without cable).
NOTHING_UNTRACED = UntracedCable((), 0.0, 0.0)


def _disc(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def _cover(seg: CableMask, traces: Sequence[Trace], radius: int) -> np.ndarray:
    """Working-scale pixels within ``radius`` of some trace."""
    cover = np.zeros(seg.mask.shape, np.uint8)
    for t in traces:
        if len(t.path) < 2:
            continue
        pts = np.round(seg.to_work(t.path)).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(cover, [pts], False, 1, thickness=2 * radius + 1)
    return cover


def _hubs_and_connectors(
    seg: CableMask, hubs: Sequence[Hub], connectors: Sequence[Connector], radius: int
) -> np.ndarray:
    """Working-scale pixels within ``radius`` of a hub or of a connector (its plug's exit too)."""
    near = cv2.dilate((hub_label_image(seg, hubs) > 0).astype(np.uint8), _disc(radius))
    for c in connectors:
        for xy in (c.xy, c.exit_xy):
            if xy is not None:
                x, y = np.round(seg.to_work(np.asarray(xy))).astype(int)
                cv2.circle(near, (int(x), int(y)), radius, 1, -1)
    return near


def find_untraced_cable(
    seg: CableMask,
    traces: Sequence[Trace],
    hubs: Sequence[Hub],
    connectors: Sequence[Connector],
    cfg: UntracedConfig,
) -> UntracedCable:
    """The stretches of the cable mask that no trace covers; see the module docstring."""
    if seg.is_empty or not seg.mask.any():
        return NOTHING_UNTRACED
    w = seg.width_work
    skeleton = skeletonize(seg.mask > 0).astype(np.uint8)
    away = 1 - _hubs_and_connectors(
        seg, hubs, connectors, max(1, int(round(cfg.hub_margin_widths * w)))
    )
    counted = skeleton & away
    total = int(counted.sum())
    if total == 0:
        return NOTHING_UNTRACED
    free = counted & (1 - _cover(seg, traces, max(1, int(round(cfg.cover_widths * w)))))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(free, connectivity=8)
    stretches, pixels = [], 0
    for i in range(1, n):
        area = int(stats[i, cv2.CC_STAT_AREA])
        if area < cfg.min_stretch_widths * w:
            continue
        xs, ys = component_pixels(labels, stats, i)
        work = np.stack([xs, ys], axis=1).astype(np.float64)
        stretches.append(seg.to_image(work))
        pixels += area
    return UntracedCable(tuple(stretches), pixels / seg.scale, pixels / total)


def untraced_warning(untraced: UntracedCable, warn_share: float) -> str | None:
    """The warning for a result with this much untraced cable, or None below ``warn_share``
    (or with nothing untraced)."""
    if not untraced.stretches or untraced.share < warn_share:
        return None
    return (
        f"{100 * untraced.share:.0f}% of the cable in the picture lies on no trace "
        f"({len(untraced.stretches)} stretch(es)): some cables may be traced only in "
        "part or not at all, or the mask holds something that is not cable"
    )
