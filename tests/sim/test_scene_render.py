"""The scene render's cache of pybullet's picture: frames drawn from it are the frames a full
render gives, cables and objects where they now lie, and a textured table keeps its texture."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np
import pytest

from app.sim.camera import Camera, CameraConfig
from app.sim.cell_config import CellConfig
from app.sim.pybullet_quiet import p
from app.sim.scene_render import SceneLayerCache, render
from app.sim.sim_scene import settled_scene_world
from app.sim.world import SimWorld


@pytest.fixture()
def world(cell: CellConfig) -> Iterator[SimWorld]:
    """A tier-1 scene with foreground objects, its own (the tests move its bodies)."""
    w, _ = settled_scene_world(1, 3, "foreground", cell)
    yield w
    w.close()


@pytest.fixture()
def camera(camera_cfg: CameraConfig) -> Camera:
    return Camera(camera_cfg).scaled(0.3)


def _shift(world: SimWorld, bodies: list[int], dx: float, dy: float) -> None:
    c = world.client
    for b in bodies:
        pos, orn = p.getBasePositionAndOrientation(b, physicsClientId=c)
        p.resetBasePositionAndOrientation(
            b, [pos[0] + dx, pos[1] + dy, pos[2]], orn, physicsClientId=c
        )


def _both(world: SimWorld, camera: Camera, cache: SceneLayerCache, seed: int) -> tuple:
    cached = render(world, camera, np.random.default_rng(seed), cache=cache)
    full = render(world, camera, np.random.default_rng(seed))
    return cached, full


def test_moved_cables_are_drawn_anew_over_the_kept_scene(world: SimWorld, camera: Camera) -> None:
    cache = SceneLayerCache()
    first, full = _both(world, camera, cache, 1)
    np.testing.assert_array_equal(first, full)
    _shift(world, [b for cab in world.cables for b in cab.links], 0.03, -0.02)
    moved, full = _both(world, camera, cache, 2)
    assert (cache.hits, cache.misses) == (1, 1)
    np.testing.assert_array_equal(moved, full)
    assert np.abs(moved.astype(int) - first.astype(int)).max() > 100  # the cables did move


def test_a_moved_object_is_drawn_where_it_now_lies(world: SimWorld, camera: Camera) -> None:
    assert world.objects
    cache = SceneLayerCache()
    first, _ = _both(world, camera, cache, 1)
    _shift(world, [world.objects[0].body], 0.5 * cache.tolerance_m, 0.0)
    render(world, camera, np.random.default_rng(1), cache=cache)
    assert (cache.hits, cache.misses) == (1, 1)  # within the tolerance: kept
    _shift(world, [world.objects[0].body], 0.02, 0.0)
    moved, full = _both(world, camera, cache, 3)
    assert cache.misses == 2
    np.testing.assert_array_equal(moved, full)
    assert np.abs(moved.astype(int) - first.astype(int)).max() > 100


def test_a_textured_table_keeps_its_texture_from_frame_to_frame(
    cell: CellConfig, camera: Camera
) -> None:
    quiet = dataclasses.replace(cell, render=dataclasses.replace(cell.render, noise_sigma=0.0))
    w, _ = settled_scene_world(1, 3, "background", quiet)
    try:
        cache = SceneLayerCache()
        a = render(w, camera, np.random.default_rng(1), textured=True, cache=cache)
        b = render(w, camera, np.random.default_rng(2), textured=True, cache=cache)
        np.testing.assert_array_equal(a, b)
        fresh = SceneLayerCache()
        c = render(w, camera, np.random.default_rng(2), textured=True, cache=fresh)
        assert np.abs(c.astype(int) - a.astype(int)).max() > 0  # another world's draw
    finally:
        w.close()


def test_another_camera_of_the_same_size_is_rendered_anew(
    world: SimWorld, camera: Camera, camera_cfg: CameraConfig
) -> None:
    cache = SceneLayerCache()
    render(world, camera, np.random.default_rng(1), cache=cache)
    ext = camera_cfg.extrinsics
    shifted = tuple(float(v) for v in np.add(ext.position_m, (0.05, 0.0, 0.0)))
    moved_cfg = dataclasses.replace(
        camera_cfg, extrinsics=dataclasses.replace(ext, position_m=shifted)
    )
    other = Camera(moved_cfg).scaled(0.3)
    assert (other.width, other.height) == (camera.width, camera.height)
    seen, full = _both(world, other, cache, 2)
    assert cache.misses == 2
    np.testing.assert_array_equal(seen, full)
