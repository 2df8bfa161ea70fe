"""The pybullet world: cables lie still, stay whole, stay on the table and in their hubs."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pybullet as p
import pytest
from scipy.spatial import cKDTree

from app.sim.camera import Camera
from app.sim.cell_config import CellConfig
from app.sim.world import (
    Hub,
    ObjectSpec,
    SimWorld,
    WorldError,
    lay_centrelines,
    smooth_centreline,
)

from .conftest import Scene


def _joint_gaps(world: SimWorld) -> np.ndarray:
    """Distances between the touching ends of consecutive links (0 for an unstretched chain)."""
    gaps = []
    for cab in world.cables:
        ends = []
        for body in cab.links:
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
            axis = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 2]
            half = axis * cab.link_length_m / 2
            ends.append((np.array(pos) - half, np.array(pos) + half))
        gaps += [np.linalg.norm(a[1] - b[0]) for a, b in itertools.pairwise(ends)]
    return np.array(gaps)


def test_cables_left_alone_stay_put_whole_and_on_the_table(tier1: Scene) -> None:
    world, cell = tier1.world, tier1.world.cell
    before = world.all_cable_points()
    world.step(1.0)
    after = world.all_cable_points()
    for a, b in zip(before, after, strict=True):
        assert np.all(np.isfinite(b))
        assert np.linalg.norm(a - b, axis=1).max() < 0.003
        assert b[:, 2].min() > cell.table.surface_z_m + cell.cable.radius_m - 0.0005
        # ends held where they were laid, in their hubs
        assert np.linalg.norm(a[[0, -1]] - b[[0, -1]], axis=1).max() < 0.0005
    gaps = _joint_gaps(world)
    assert gaps.max() < 0.001 and gaps.mean() < 5e-5  # links stay joined: no stretching


def test_cable_ends_sit_at_their_hubs(tier1: Scene) -> None:
    cell = tier1.world.cell
    hubs = np.array([[h.x_m, h.y_m] for h, _ in tier1.world.hubs])
    for pts in tier1.world.all_cable_points():
        for end in (pts[0], pts[-1]):
            d = np.abs(hubs - end[:2])
            k = int(np.argmin(np.hypot(*d.T)))
            assert d[k, 0] < cell.hubs.along_m / 2
            assert abs(d[k, 1] - cell.hubs.across_m / 2) < 0.002  # on the hub's inner edge


def test_a_later_cable_is_laid_over_an_earlier_one() -> None:
    line = np.linspace(-0.2, 0.2, 201)
    first = np.column_stack([np.full_like(line, 0.4), line])
    second = np.column_stack([0.4 + line, np.zeros_like(line)])
    low, high = lay_centrelines([first, second], 0.004, 0.2, 0.0002)
    base = 0.2 + 0.002 + 0.0002
    assert np.allclose(low[:, 2], base)
    mid = np.argmin(np.hypot(high[:, 0] - 0.4, high[:, 1]))
    assert high[mid, 2] == pytest.approx(base + 0.0042)
    assert high[0, 2] == pytest.approx(base) and high[-1, 2] == pytest.approx(base)


def test_dropped_object_rests_on_the_cable_it_was_dropped_on(cell: CellConfig) -> None:
    with SimWorld(cell) as world:
        world.add_hub(Hub(0.4, 0.3))
        world.add_hub(Hub(0.4, -0.3))
        y = np.linspace(0.275, -0.275, 300)
        world.add_cables([np.column_stack([0.4 + 0.05 * np.sin(np.pi * y / 0.275), y])])
        world.settle()
        obj = world.drop_object(
            ObjectSpec("box", 0.4, 0.0, 0.3, (0.05, 0.04), 0.02, (0.6, 0.8, 0.6))
        )
        world.settle()
        pos, _ = world.object_pose(obj)
        top = cell.table.surface_z_m + cell.cable.diameter_m
        assert np.hypot(pos[0] - 0.4, pos[1]) < 0.03  # it may slide a little off the top
        assert top - 0.001 < pos[2] - 0.01 < top + 0.004  # lying on the cable, not through it
        pts = world.cable_points(0)
        assert pts[:, 2].min() > cell.table.surface_z_m + 0.0015


@pytest.mark.parametrize("speed", [0.0, 0.03])
def test_a_cylinder_on_its_side_comes_to_rest_on_the_table(cell: CellConfig, speed: float) -> None:
    """A cylinder a declutter lets go of can land on its side. It rolls at most a little way
    and stops (without rolling friction pybullet's cylinder gains speed, rolls off the table
    and falls for ever, and the world never rests again)."""
    with SimWorld(cell) as world:
        obj = world.drop_object(
            ObjectSpec("cylinder", 0.4, 0.3, 0.0, (0.02, 0.02), 0.04, (0.6, 0.8, 0.6))
        )
        world.step(0.5)
        side = p.getQuaternionFromEuler([np.pi / 2, 0.0, 0.0])
        z = cell.table.surface_z_m + 0.0105
        p.resetBasePositionAndOrientation(
            obj.body, [0.4, 0.3, z], side, physicsClientId=world.client
        )
        p.resetBaseVelocity(
            obj.body, [speed, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=world.client
        )
        world.step(3.0)
        pos, _ = world.object_pose(obj)
        velocity, _ = p.getBaseVelocity(obj.body, physicsClientId=world.client)
        assert np.hypot(pos[0] - 0.4, pos[1] - 0.3) < 0.02
        assert pos[2] == pytest.approx(z, abs=0.002)  # on the table
        assert np.linalg.norm(velocity) < 1e-3


def test_a_cable_needs_hubs(cell: CellConfig) -> None:
    with SimWorld(cell) as world, pytest.raises(WorldError, match="hubs"):
        world.add_cables([np.array([[0.3, 0.1], [0.5, 0.1]])])


def test_the_parked_robot_is_out_of_the_cameras_view(cell: CellConfig, camera_cfg) -> None:
    with SimWorld(cell) as world:
        robot = world.add_robot()
        world.step(0.5)
        cam = Camera(camera_cfg)
        _, _, _, _, seg = p.getCameraImage(
            cam.width // 4,
            cam.height // 4,
            cam.view_matrix(),
            cam.scaled(0.25).projection_matrix(),
            renderer=p.ER_TINY_RENDERER,
            physicsClientId=world.client,
        )
        assert not np.any(np.asarray(seg) == robot)
        assert p.getNumJoints(robot, physicsClientId=world.client) > 14


def test_a_parked_joint_outside_its_limits_is_refused(cell: CellConfig) -> None:
    bad = dataclasses.replace(
        cell, robot=dataclasses.replace(cell.robot, park_right_rad=(0.0, 2.0, 0, 0, 0, 0, 0))
    )
    with SimWorld(bad) as world, pytest.raises(WorldError, match="yumi_joint_2_r"):
        world.add_robot()


def test_crossing_cables_lie_over_each_other_not_through(tier1: Scene) -> None:
    world = tier1.world
    d = world.cell.cable.diameter_m
    curves = [smooth_centreline(pts, 0.001) for pts in world.all_cable_points()]
    pairs = 0
    for i, a in enumerate(curves):
        for j in range(i, len(curves)):
            b = curves[j]
            close = cKDTree(b[:, :2]).query_ball_point(a[:, :2], 0.5 * d)
            for k, hits in enumerate(close):
                for m in hits:
                    if i == j and abs(k - m) < 40:  # the same stretch of one cable
                        continue
                    pairs += 1
                    assert abs(a[k, 2] - b[m, 2]) > 0.85 * d
    assert pairs > 0
