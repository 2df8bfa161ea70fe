"""Shared helpers of the perception tests: the shipped config and hand-made scenes."""

from __future__ import annotations

import numpy as np
import pytest

from app.config import PerceptionConfig, load_perception_config
from app.scenes.synthetic import SceneSpec


@pytest.fixture(scope="session")
def cfg() -> PerceptionConfig:
    return load_perception_config()


def spec(width: int = 960, height: int = 540, cable_width_px: float = 6.0, **kw) -> SceneSpec:
    """A plain scene spec for hand-made scenes (targets are ignored by render_paths)."""
    return SceneSpec(width=width, height=height, cable_width_px=cable_width_px, **kw)


def hubs_for(width: int, height: int, cable_width_px: float) -> list[tuple[float, ...]]:
    """Two hubs at the left and right edges, sized like the real ones relative to a cable."""
    hw, hh = 12.0 * cable_width_px, 20.0 * cable_width_px
    cy = height / 2.0
    return [
        (0.02 * width, cy - hh / 2, 0.02 * width + hw, cy + hh / 2),
        (0.98 * width - hw, cy - hh / 2, 0.98 * width, cy + hh / 2),
    ]


def wave(x0: float, x1: float, y: float, amp: float, periods: float, phase: float = 0.0):
    """A smooth sine-shaped cable from (x0, y) to (x1, y)."""
    x = np.linspace(x0, x1, 800)
    t = (x - x0) / (x1 - x0)
    # Flat near both ends so that each leaves its hub straight.
    envelope = np.sin(np.pi * t) ** 2
    return np.stack([x, y + amp * envelope * np.sin(2 * np.pi * periods * t + phase)], axis=1)


def straight(x0: float, x1: float, y_mid: float, angle_deg: float, offset_at_hubs: float):
    """A straight cable through (middle, ``y_mid``) at ``angle_deg``, bent near both ends to
    reach its plug at ``offset_at_hubs`` from ``y_mid``."""
    x = np.linspace(x0, x1, 700)
    y = y_mid + (x - (x0 + x1) / 2) * np.tan(np.radians(angle_deg))
    t = np.clip(np.abs(x - (x0 + x1) / 2) / ((x1 - x0) / 2), 0, 1) ** 4
    return np.stack([x, (1 - t) * y + t * (y_mid + offset_at_hubs)], axis=1)
