"""Typed values passed between the perception stages.

Coordinates are image pixels ``[x, y]`` (x = column, y = row, origin at the top-left pixel's
centre), as in CONTRACTS.md, unless a name says ``work`` (the working scale of the segmentation).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np


class Polarity(StrEnum):
    """Whether cables are lighter or darker than the table, decided from the image."""

    LIGHT_ON_DARK = "light_on_dark"
    DARK_ON_LIGHT = "dark_on_light"


class StopReason(StrEnum):
    """Why a single-cable trace ended."""

    CONNECTOR = "connector"  # reached another connector: the cable's partner, if all went well
    HUB = "hub"  # ran into a hub away from any connector
    # back at a connector of the hub it started from, which ``end_connector`` names; cables
    # run from hub to hub (unless the config says otherwise), so the trace went wrong
    OWN_HUB = "own_hub"
    IMAGE_EDGE = "image_edge"  # left the picture
    LOST = "lost"  # no cable ahead, not even across a short gap
    LOOP = "loop"  # came back to where it had been, heading the same way
    MAX_LENGTH = "max_length"  # longer than any cable in the picture could be
    NOT_ON_CABLE = "not_on_cable"  # the start point is not on a cable


@dataclass(frozen=True)
class Hub:
    """A dark rectangular hub; ``corners`` is its (4, 2) rotated rectangle in image pixels."""

    id: int
    corners: np.ndarray
    darkness: float  # how much darker than the table, grey levels

    @property
    def box(self) -> tuple[int, int, int, int]:
        """Axis-aligned bounding box ``[x0, y0, x1, y1]`` in whole pixels."""
        x0, y0 = np.floor(self.corners.min(axis=0)).astype(int)
        x1, y1 = np.ceil(self.corners.max(axis=0)).astype(int)
        return int(x0), int(y0), int(x1), int(y1)


@dataclass(frozen=True)
class Connector:
    """Where a trace starts: a cable entering a hub, a free cable end, or a user's start point."""

    id: int
    xy: tuple[float, float]
    heading_rad: float | None  # direction into the cable at ``exit_xy``; None = unknown
    hub: int | None
    score: float
    # Where the cable leaves the connector's plug (the plug hides its first few widths);
    # None when there is no plug: the cable starts right at ``xy``.
    exit_xy: tuple[float, float] | None = None


@dataclass(frozen=True)
class Trace:
    """One single-cable trace from a connector, in image pixels."""

    start_connector: int
    path: np.ndarray  # (N, 2) float, from the start connector along the cable
    stop: StopReason
    end_connector: int | None

    @property
    def length_px(self) -> float:
        if len(self.path) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())
