"""Image pixels to table points: what the skills need of a camera model.

The perception plans are in image pixels; the skills move the TCP in the world frame. Any
object with a ``pixel_to_table`` method (the simulated or the calibrated camera, a test's
affine fake) will do."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np


class TableProjection(Protocol):
    """Image pixel (x right, y down) to the point of the table top it sees."""

    def pixel_to_table(self, xy: Sequence[float]) -> tuple[float, float]:
        """World (x, y), metres, of the table-top point seen at pixel ``xy``."""
        ...


def to_table(projection: TableProjection, xy: Sequence[float]) -> np.ndarray:
    """``projection.pixel_to_table(xy)`` as a (2,) float array."""
    return np.asarray(projection.pixel_to_table((float(xy[0]), float(xy[1]))), dtype=float)
