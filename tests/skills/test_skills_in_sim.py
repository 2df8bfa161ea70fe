"""The skills in the simulated cell (pybullet DIRECT), through the gated pybullet backend, on
small hand-made scenes: a push parts two touching cables, a dilation spreads a cluster, a
pick-and-place carries a box to its drop point (and two at once, one per arm); the cables stay
whole, on the table and in their hubs; the gripper's fingers touch cables."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.spatial import cKDTree

from app.backends.camera_projection import CameraTableProjection, straight_push_plan
from app.backends.gated_backend import GatedBackend
from app.backends.pybullet_backend import PybulletBackend
from app.perception.dilation_plan import DilationPlan
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.sim.camera import Camera, load_camera_config
from app.sim.cell_config import CellConfig, load_cell_config
from app.sim.pybullet_quiet import p
from app.sim.world import Hub, ObjectSpec, SimWorld, smooth_centreline
from skills.bimanual import run_together
from skills.cluster_dilation import ClusterDilation
from skills.divergence_push import DivergencePush
from skills.pick_and_place import PickAndPlace
from skills.sequence import execute_plan

#: Largest gap allowed between the ends of neighbouring links of a cable.
_MAX_LINK_GAP_M = 0.002


@pytest.fixture(scope="module")
def cell() -> CellConfig:
    return load_cell_config()


@pytest.fixture(scope="module")
def camera() -> Camera:
    return Camera(load_camera_config())


@dataclass
class Cell:
    """A small world with the robot, its gated backend and the camera's table projection."""

    world: SimWorld
    backend: GatedBackend
    projection: CameraTableProjection
    kin: YumiKinematics
    cfg: RobotConfig


def _cell(
    cell: CellConfig,
    camera: Camera,
    kin: YumiKinematics,
    cfg: RobotConfig,
    hubs: Sequence[tuple[float, float]],
    centrelines: Sequence[np.ndarray],
) -> Cell:
    world = SimWorld(cell)
    world.add_robot()
    for x, y in hubs:
        world.add_hub(Hub(x, y))
    world.add_cables(list(centrelines))
    world.settle()
    inner = PybulletBackend(world, camera, joints={a: kin.arm_joints(a) for a in ARMS})
    projection = CameraTableProjection(camera, cell.table.surface_z_m)
    return Cell(world, GatedBackend(inner, kin, cfg), projection, kin, cfg)


def _link_ends(world: SimWorld, index: int) -> np.ndarray:
    """(n_links, 2, 3): each link's two end points."""
    cable = world.cables[index]
    ends = []
    for body in cable.links:
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
        axis = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 2]
        half = 0.5 * cable.link_length_m * axis
        ends.append((np.array(pos) - half, np.array(pos) + half))
    return np.array(ends)


def _assert_cables_sound(world: SimWorld, ends_before: list[np.ndarray]) -> None:
    """Every cable whole (no gap between links), on the table (no link below its top, none
    flying off) and held in its hubs (end links where they were)."""
    top = world.cell.table.surface_z_m
    radius = world.cell.cable.radius_m
    for i in range(len(world.cables)):
        ends = _link_ends(world, i)
        gaps = np.linalg.norm(ends[1:, 0] - ends[:-1, 1], axis=1)
        assert gaps.max() < _MAX_LINK_GAP_M, f"cable {i} broke: a {gaps.max() * 1e3:.1f} mm gap"
        centres = ends.mean(axis=1)
        assert centres[:, 2].min() > top + radius - 0.001, f"cable {i} sank into the table"
        assert centres[:, 2].max() < top + 0.02, f"cable {i} left the table"
        for k in (0, -1):
            moved = np.linalg.norm(centres[k] - ends_before[i][k].mean(axis=0))
            assert moved < 0.002, f"cable {i}'s end {k} left its hub by {moved * 1e3:.1f} mm"


def _all_ends(world: SimWorld) -> list[np.ndarray]:
    return [_link_ends(world, i) for i in range(len(world.cables))]


@pytest.fixture
def parted(
    cell: CellConfig, camera: Camera, kin: YumiKinematics, cfg: RobotConfig
) -> Iterator[Cell]:
    """Two cables between two hubs, touching around (0.35, 0) where they run parallel and
    bowing apart towards the hubs (2 cm apart 15 cm from the touching point; the slack
    a real cable has)."""
    x0, hub_y = 0.35, 0.18
    y = np.linspace(-hub_y + 0.025, hub_y - 0.025, 120)
    bow = 0.035 * (y / (hub_y - 0.025)) ** 2
    lines = [np.column_stack([x0 - 0.002 - bow, y]), np.column_stack([x0 + 0.002 + bow, y])]
    c = _cell(cell, camera, kin, cfg, [(x0, -hub_y), (x0, hub_y)], lines)
    yield c
    c.world.close()


def _centrelines(world: SimWorld) -> list[np.ndarray]:
    """Every cable's smooth centreline, a point every half millimetre (its links are 20 mm
    long: their joints alone would put a cable up to 10 mm from where it lies)."""
    return [smooth_centreline(pts, 0.0005) for pts in world.all_cable_points()]


def _separation_at(world: SimWorld, point: np.ndarray, window_m: float = 0.015) -> float:
    """Centre distance between cables 0 and 1 near ``point`` (x, y)."""
    a, b = _centrelines(world)[:2]
    a = a[np.hypot(*(a[:, :2] - point).T) < window_m]
    b = b[np.hypot(*(b[:, :2] - point).T) < window_m]
    return float(np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2).min())


def test_the_fingers_collide_with_cable_links(parted: Cell) -> None:
    world, kin = parted.world, parted.kin
    top = world.cell.table.surface_z_m
    # the closed fingertips 3 mm above the table, over the touching point: into both cables
    ik = kin.solve_ik("right", [0.35, 0.0, top + 0.003], np.pi / 2)
    assert ik.q is not None
    inner = parted.backend.inner
    assert isinstance(inner, PybulletBackend)
    inner.reset_joints({"right": ik.q})
    p.performCollisionDetection(physicsClientId=world.client)
    names = {
        j: p.getJointInfo(world.robot, j, physicsClientId=world.client)[12].decode()
        for j in range(p.getNumJoints(world.robot, physicsClientId=world.client))
    }
    touched = set()
    for cable in world.cables:
        for link in cable.links:
            for contact in p.getContactPoints(world.robot, link, physicsClientId=world.client):
                touched.add(names[contact[3]])
    assert {"gripper_r_finger_r", "gripper_r_finger_l"} & touched, touched


def test_a_divergence_push_parts_two_touching_cables(parted: Cell) -> None:
    world, kin, cfg = parted.world, parted.kin, parted.cfg
    through = np.array([0.35, 0.0])
    before = _separation_at(world, through)
    width = world.cell.cable.diameter_m
    assert before < 1.1 * width  # touching
    ends = _all_ends(world)
    push = straight_push_plan(parted.projection, (0.35, -0.09), tuple(through), (0.35, 0.04))
    plan = DivergencePush(kin, cfg).plan(push, parted.projection)
    assert plan.ok, plan.outcome.message
    outcome = execute_plan(parted.backend, plan)
    assert outcome.ok, outcome.message
    world.step(0.5)  # let the cables come to rest
    after = _separation_at(world, through)
    assert after - before >= 2 * width, f"separation {before * 1e3:.1f} -> {after * 1e3:.1f} mm"
    _assert_cables_sound(world, ends)


def _cluster(
    cell: CellConfig,
    camera: Camera,
    kin: YumiKinematics,
    cfg: RobotConfig,
    spacing_m: float = 0.013,
    bow_m: float = 0.03,
) -> Cell:
    """Four parallel cables ``spacing_m`` apart around (0.38, 0.05), the two nearest that far
    from it, all bowed alike by ``bow_m`` (slack) between two hubs."""
    px, py, hub_dy = 0.38, 0.05, 0.16
    y = np.linspace(py - hub_dy + 0.025, py + hub_dy - 0.025, 100)
    bow = bow_m * ((y - py) / (hub_dy - 0.025)) ** 2
    offsets = (-2 * spacing_m, -spacing_m, spacing_m, 2 * spacing_m)
    lines = [np.column_stack([px + dx + bow, y]) for dx in offsets]
    hubs = [(px + 0.02, py - hub_dy), (px + 0.02, py + hub_dy)]
    return _cell(cell, camera, kin, cfg, hubs, lines)


def _slack_cluster(
    cell: CellConfig,
    camera: Camera,
    kin: YumiKinematics,
    cfg: RobotConfig,
    spacing_m: float,
    amplitude_m: float,
    wavelength_m: float,
) -> Cell:
    """Four cables ``spacing_m`` apart around (0.38, 0.05), the two nearest that far from it,
    each waving across its line (``amplitude_m``, ``wavelength_m``; neighbours a quarter wave
    apart) between two hubs: cable with slack where the gripper opens, as in a cluster of a
    real scene. (The bowed cables of :func:`_cluster` are nearly taut there: opening the
    fingers among them stretches them, and they spring back once the fingers lift.)"""
    px, py, hub_dy = 0.38, 0.05, 0.16
    y = np.linspace(py - hub_dy + 0.025, py + hub_dy - 0.025, 160)
    envelope = np.clip((hub_dy - 0.025 - np.abs(y - py)) / 0.03, 0.0, 1.0)  # straight at hubs
    offsets = (-2 * spacing_m, -spacing_m, spacing_m, 2 * spacing_m)
    lines = [
        np.column_stack(
            [
                px
                + dx
                + amplitude_m
                * envelope
                * np.sin(2 * np.pi * (y - py) / wavelength_m + ((k + 1) % 2) * np.pi / 2),
                y,
            ]
        )
        for k, dx in enumerate(offsets)
    ]
    return _cell(cell, camera, kin, cfg, [(px, py - hub_dy), (px, py + hub_dy)], lines)


@pytest.fixture
def cluster(
    cell: CellConfig, camera: Camera, kin: YumiKinematics, cfg: RobotConfig
) -> Iterator[Cell]:
    """Four parallel cables 13 mm apart around p* = (0.38, 0.05) (see :func:`_cluster`)."""
    c = _cluster(cell, camera, kin, cfg)
    yield c
    c.world.close()


def _clearance(world: SimWorld, point: np.ndarray) -> float:
    """Distance from ``point`` (x, y) to the nearest cable centreline point."""
    return min(float(np.hypot(*(c[:, :2] - point).T).min()) for c in _centrelines(world))


def _free_area_m2(world: SimWorld, point: np.ndarray, radius_m: float) -> float:
    """Area of the disc of ``radius_m`` around ``point`` farther than a cable width from
    every cable's centreline (on a 1 mm grid)."""
    step = 0.001
    grid = np.mgrid[-radius_m:radius_m:step, -radius_m:radius_m:step].reshape(2, -1).T
    grid = grid[np.hypot(*grid.T) <= radius_m] + point
    lines = cKDTree(np.vstack([c[:, :2] for c in _centrelines(world)]))
    distance, _ = lines.query(grid)
    return float(np.count_nonzero(distance > world.cell.cable.diameter_m)) * step**2


def _dilate(c: Cell, point: np.ndarray) -> None:
    pixel = c.projection.table_to_pixel(*point)
    dilation = DilationPlan(pixel, pixel, 20.0, 400.0, 10.0, 0.0)
    plan = ClusterDilation(c.kin, c.cfg).plan(dilation, c.projection)
    assert plan.ok, plan.outcome.message
    outcome = execute_plan(c.backend, plan)
    assert outcome.ok, outcome.message
    c.world.step(0.5)


@pytest.mark.parametrize(
    ("shape", "shift_m"),
    [
        (("bowed", 0.013, 0.03), 0.0),
        (("bowed", 0.011, 0.03), 0.0),
        (("bowed", 0.015, 0.02), 0.003),
        (("slack", 0.011, 0.008, 0.06), 0.0),
        (("slack", 0.013, 0.010, 0.08), 0.0),
        (("slack", 0.013, 0.008, 0.045), 0.0),
    ],
)
def test_a_cluster_dilation_frees_room_around_p_star(
    cell: CellConfig,
    camera: Camera,
    kin: YumiKinematics,
    cfg: RobotConfig,
    shape: tuple,
    shift_m: float,
) -> None:
    kind, *sizes = shape
    make = _cluster if kind == "bowed" else _slack_cluster
    c = make(cell, camera, kin, cfg, *sizes)
    try:
        point = np.array([0.38 + shift_m, 0.05])
        before = _free_area_m2(c.world, point, 0.03)
        ends = _all_ends(c.world)
        _dilate(c, point)
        after = _free_area_m2(c.world, point, 0.03)
        assert after >= 1.2 * before, f"free area {before * 1e4:.1f} -> {after * 1e4:.1f} cm^2"
        _assert_cables_sound(c.world, ends)
    finally:
        c.world.close()


@pytest.mark.xfail(
    strict=True,
    reason="known defect: the opened fingers push the cables out of the way, but while the "
    "wrist turns a finger hooks a cable where it crosses the fingers' circle and drags it in "
    "across p*: the nearest cable goes from 10.3 to 5.0 mm, 14.3 needed (the free area within "
    "3 cm still grows, 16.0 to 23.2 cm^2). Without the turn (skills.dilation_turn_rad 0) it "
    "goes to 19.0 mm here, but over generated scenes it frees less room (run.py "
    "bench-dilation)",
)
def test_a_cluster_dilation_spreads_the_cables_around_p_star(
    cell: CellConfig, camera: Camera, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    c = _slack_cluster(cell, camera, kin, cfg, 0.013, 0.010, 0.08)
    try:
        point = np.array([0.38, 0.05])
        before = _clearance(c.world, point)
        ends = _all_ends(c.world)
        _dilate(c, point)
        after = _clearance(c.world, point)
        width = c.world.cell.cable.diameter_m
        assert after >= before + width, f"clearance {before * 1e3:.1f} -> {after * 1e3:.1f} mm"
        _assert_cables_sound(c.world, ends)
    finally:
        c.world.close()


def test_pick_and_place_carries_a_box_to_the_drop_point(cluster: Cell, cell: CellConfig) -> None:
    world, kin, cfg = cluster.world, cluster.kin, cluster.cfg
    yaw, size, height = 0.3, (0.04, 0.03), 0.025
    obj = world.drop_object(ObjectSpec("box", 0.30, -0.10, yaw, size, height, (0.8, 0.5, 0.5)))
    world.settle()
    start, _ = world.object_pose(obj)
    ends = _all_ends(world)
    drop = np.array([0.22, -0.35])
    plan = PickAndPlace(kin, cfg).plan(start[:2], yaw + np.pi / 2, height, drop)
    assert plan.ok, plan.outcome.message
    outcome = execute_plan(cluster.backend, plan)
    assert outcome.ok, outcome.message
    world.step(0.5)
    final, _ = world.object_pose(obj)
    # held by the gripper's force, both fingers as one: it does not slip on the way
    assert np.linalg.norm(final[:2] - drop) < 0.01, final
    assert np.linalg.norm(final[:2] - start[:2]) > 0.2
    assert final[2] == pytest.approx(cell.table.surface_z_m + height / 2, abs=0.003)  # lying flat
    _assert_cables_sound(world, ends)


def test_both_arms_carry_a_box_each_at_once(cluster: Cell, cell: CellConfig) -> None:
    """Two boxes either side of the cables, one per arm, picked and placed together: both
    reach their drop points, in less simulated time (the six gripper commands included, one
    after the other) than the two picks' arm motions alone would take in turn, and the
    cables stay sound."""
    world, kin, cfg = cluster.world, cluster.kin, cluster.cfg
    height = 0.025
    boxes = {
        "right": (
            ObjectSpec("box", 0.30, -0.13, 0.3, (0.04, 0.03), height, (0.8, 0.5, 0.5)),
            np.array([0.22, -0.35]),
        ),
        "left": (
            ObjectSpec("box", 0.30, 0.25, -0.2, (0.04, 0.03), height, (0.5, 0.6, 0.8)),
            np.array([0.22, 0.35]),
        ),
    }
    bodies = {arm: world.drop_object(spec) for arm, (spec, _) in boxes.items()}
    world.settle()
    ends = _all_ends(world)
    pick = PickAndPlace(kin, cfg)
    plans = {}
    for arm, (spec, drop) in boxes.items():
        start, _ = world.object_pose(bodies[arm])
        plans[arm] = pick.plan(start[:2], spec.yaw_rad + np.pi / 2, height, drop, arm=arm)
        assert plans[arm].ok, plans[arm].outcome.message
    plan = run_together(plans["left"], plans["right"], kin, cfg)
    assert plan.ok, plan.outcome.message
    t0 = world.sim_time_s
    outcome = execute_plan(cluster.backend, plan)
    assert outcome.ok, outcome.message
    elapsed = world.sim_time_s - t0
    in_turn = sum(traj.duration_s for p_ in plans.values() for traj in p_.trajectories)
    assert elapsed < in_turn, (elapsed, in_turn)
    world.step(0.5)
    for arm, (_, drop) in boxes.items():
        final, _ = world.object_pose(bodies[arm])
        assert np.linalg.norm(final[:2] - drop) < 0.01, (arm, final)
    _assert_cables_sound(world, ends)
