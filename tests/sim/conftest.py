"""Shared simulated scenes for the tests of app/sim (built once per session, pybullet DIRECT)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pytest

from app.sim.camera import Camera, CameraConfig, load_camera_config
from app.sim.cell_config import CellConfig, load_cell_config
from app.sim.sim_scene import make_sim_scene
from app.sim.world import SimWorld


@dataclass
class Scene:
    """A rendered scene, its ground truth and its (still open) world."""

    image: np.ndarray
    gt: dict
    world: SimWorld
    camera: Camera


@pytest.fixture(scope="session")
def cell() -> CellConfig:
    """The shipped cell config."""
    return load_cell_config()


@pytest.fixture(scope="session")
def camera_cfg() -> CameraConfig:
    """The shipped camera calibration."""
    return load_camera_config()


def _scene(tier: int, seed: int, clutter: str, cell: CellConfig, cam: CameraConfig) -> Scene:
    image, gt, world = make_sim_scene(tier, seed, clutter, cell, cam)
    return Scene(image, gt, world, Camera(cam))


@pytest.fixture(scope="session")
def tier1(cell: CellConfig, camera_cfg: CameraConfig) -> Iterator[Scene]:
    """Tier 1, seed 0, no clutter."""
    scene = _scene(1, 0, "none", cell, camera_cfg)
    yield scene
    scene.world.close()


@pytest.fixture(scope="session")
def cluttered(cell: CellConfig, camera_cfg: CameraConfig) -> Iterator[Scene]:
    """Tier 1, seed 2, foreground objects on the cables."""
    scene = _scene(1, 2, "foreground", cell, camera_cfg)
    yield scene
    scene.world.close()
