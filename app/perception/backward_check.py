"""The junction guide asked along each trace run backwards: where it would have gone elsewhere.

A trace is made forwards, the guide steering it where another cable comes near. Where the
trace left its cable for another one, the same trace run backwards comes along that other
cable, with that cable's own history behind it, and the guide, asked there, sends it on along
that cable rather than back onto the first one. So a place where the guide, asked along the
reversed trace, prefers another heading by far to the one the reversed trace takes is a sign
that the trace took a wrong branch there (or, already wrong, switched again). Along a trace
that follows its cable the guide, with the true history, agrees almost everywhere.

It reads the picture and the traces only. The redraws use the number of such places to choose
between draws that explain the picture equally well (:mod:`app.perception.redraws`); measured
in docs/MEASUREMENTS.md, "Redraws".

Every length is in cable widths: the reversed trace is resampled every half width and the
guide asked every width, where the mask within 2 widths of the point holds more than
``CROWDED_SHARE`` times the cable one straight cable would put there (another cable comes
near: the only places the tracer asks the guide at all).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.perception.junction_model import (
    AHEAD_WIDTHS,
    HEADING_BINS_DEG,
    HISTORY_WIDTHS,
    JunctionCropper,
    JunctionModel,
)
from app.perception.segmentation import CableMask
from app.perception.types import Trace

SAMPLE_WIDTHS = 0.5
"""The reversed trace's resampling step."""
ASK_EVERY_WIDTHS = 1.0
CROWDED_RADIUS_WIDTHS = 2.0
CROWDED_SHARE = 1.5
"""Mask within the radius, over what one straight cable through it covers (4 w^2)."""


@dataclass(frozen=True)
class BackwardCheck:
    """Where the guide, asked along the reversed traces, would have gone elsewhere."""

    places: tuple[tuple[float, float], ...]  # image pixels, one per disagreeing answer
    asked: int  # answers asked for

    @property
    def disagreements(self) -> int:
        return len(self.places)


def _resampled(path: np.ndarray, step: float) -> np.ndarray:
    """``path`` resampled every ``step`` along its length (its first point kept)."""
    lengths = np.linalg.norm(np.diff(path, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(lengths)])
    at = np.arange(0.0, along[-1] + 1e-9, step)
    return np.column_stack([np.interp(at, along, path[:, 0]), np.interp(at, along, path[:, 1])])


class BackwardChecker:
    """The backward check over one picture (``seg``): built once, it checks any number of
    trace sets (the redraws' draws) against the same crops of the image."""

    def __init__(
        self, seg: CableMask, guide: JunctionModel, min_angle_deg: float, min_ratio: float
    ) -> None:
        """A place disagrees where ``guide``'s best heading lies more than ``min_angle_deg``
        from the way the reversed trace goes on (its point ``AHEAD_WIDTHS`` on) and is at
        least ``min_ratio`` times as probable as that way."""
        self._seg = seg
        self._guide = guide
        self._min_angle = min_angle_deg
        self._min_ratio = min_ratio
        w = self._width = seg.width_work
        if w <= 0.0:
            return
        self._cropper = JunctionCropper(seg.gray_work, seg.mask, seg.polarity, seg.contrast, w)
        self._mask = seg.mask > 0
        r = self._r = int(math.ceil(CROWDED_RADIUS_WIDTHS * w))
        yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
        self._disk = xx**2 + yy**2 <= (CROWDED_RADIUS_WIDTHS * w) ** 2
        self._crowded = CROWDED_SHARE * 2.0 * CROWDED_RADIUS_WIDTHS * w * w

    def check(self, traces: Sequence[Trace]) -> BackwardCheck:
        """Ask the guide along every trace of ``traces`` run backwards."""
        if self._width <= 0.0:
            return BackwardCheck((), 0)
        places: list[tuple[float, float]] = []
        asked = 0
        for trace in traces:
            if len(trace.path) >= 2:
                asked += self._check_one(np.asarray(trace.path, np.float64), places)
        return BackwardCheck(tuple(places), asked)

    def _crowded_at(self, x: float, y: float) -> bool:
        """Another cable comes near (x, y), working pixels, away from the image's edge."""
        r, (h, w) = self._r, self._mask.shape
        xi, yi = int(round(x)), int(round(y))
        if yi - r < 0 or xi - r < 0 or yi + r >= h or xi + r >= w:
            return False
        around = self._mask[yi - r : yi + r + 1, xi - r : xi + r + 1][self._disk]
        return bool(around.sum() >= self._crowded)

    def _check_one(self, path: np.ndarray, places: list[tuple[float, float]]) -> int:
        """Check one trace (image pixels); add its disagreeing places, return the answers
        asked for."""
        back = int(round(HISTORY_WIDTHS / SAMPLE_WIDTHS))
        ahead = int(round(AHEAD_WIDTHS / SAMPLE_WIDTHS))
        every = max(1, int(round(ASK_EVERY_WIDTHS / SAMPLE_WIDTHS)))
        turn = max(1, int(round(1.0 / SAMPLE_WIDTHS)))  # the heading over the last width
        rev = _resampled(self._seg.to_work(path)[::-1], SAMPLE_WIDTHS * self._width)
        asked = 0
        for k in range(back, len(rev) - ahead, every):
            x, y = rev[k]
            if not self._crowded_at(x, y):
                continue
            d = rev[k] - rev[k - turn]
            heading = math.atan2(d[1], d[0])
            crop = self._cropper.crop((x, y), heading, rev[k - back : k + 1])
            p = self._guide.probabilities(crop)
            asked += 1
            on = rev[k + ahead] - rev[k]
            way = (math.degrees(math.atan2(on[1], on[0]) - heading) + 180.0) % 360.0 - 180.0
            p_way = float(np.interp(way, HEADING_BINS_DEG, p, left=0.0, right=0.0))
            best = int(np.argmax(p))
            off = abs(HEADING_BINS_DEG[best] - way) > self._min_angle
            if off and p[best] >= self._min_ratio * max(p_way, 1e-6):
                ix, iy = self._seg.to_image(rev[k][None])[0]
                places.append((float(ix), float(iy)))
        return asked
