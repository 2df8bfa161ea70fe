"""Free space in the pybullet backend: while the cables rest and the robot is clear of
everything, its moves pass without physics; near anything, and for whatever moves, the physics
runs."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from app.backends.pybullet_backend import PybulletBackend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.trajectory import JointTrajectory, plan_joint_move, plan_line_move
from app.sim.camera import Camera, load_camera_config
from app.sim.cell_config import CellConfig, load_cell_config
from app.sim.pybullet_quiet import p
from app.sim.world import Hub, ObjectSpec, SimWorld
from skills.pick_and_place import PickAndPlace
from skills.sequence import GripperCommand


@pytest.fixture(scope="module")
def cell() -> CellConfig:
    return load_cell_config()


@pytest.fixture
def world(cell: CellConfig) -> Iterator[SimWorld]:
    """The robot, two hubs and one cable between them (a gentle S under the right arm's
    reach), settled."""
    w = SimWorld(cell)
    w.add_robot()
    w.add_hub(Hub(0.4, 0.3))
    w.add_hub(Hub(0.4, -0.3))
    y = np.linspace(0.275, -0.275, 300)
    w.add_cables([np.column_stack([0.4 + 0.05 * np.sin(np.pi * y / 0.275), y])])
    w.settle()
    yield w
    w.close()


@pytest.fixture
def sim(world: SimWorld, kin: YumiKinematics) -> PybulletBackend:
    camera = Camera(load_camera_config()).scaled(0.25)
    return PybulletBackend(world, camera, joints={a: kin.arm_joints(a) for a in ARMS})


def _move_to(
    kin: YumiKinematics, cfg: RobotConfig, start: np.ndarray, xyz: tuple[float, float, float]
) -> JointTrajectory:
    ik = kin.solve_ik("right", list(xyz), np.pi, q_start=start)
    assert ik.q is not None, ik.reason
    result = plan_joint_move(kin, "right", ik.q, cfg, start=start)
    assert result.trajectory is not None, result.reason
    return result.trajectory


def test_a_move_high_above_the_cable_passes_without_physics_and_leaves_it_still(
    sim: PybulletBackend, world: SimWorld, kin: YumiKinematics, cfg: RobotConfig, cell: CellConfig
) -> None:
    high = cell.table.surface_z_m + 0.12
    traj = _move_to(kin, cfg, kin.arm_joints("right"), (0.45, -0.1, high))
    before = world.movable_positions()
    t0 = sim.now_s()
    assert sim.execute(traj).ok
    # All but the rest check's first window (and the arrival) passes without physics.
    assert sim.skipped_s >= traj.duration_s - 0.2
    assert sim.now_s() - t0 >= traj.duration_s
    np.testing.assert_allclose(sim.joint_state()["right"], traj.goal, atol=1e-6)
    assert np.linalg.norm(world.movable_positions() - before, axis=1).max() < 5e-4


def test_a_move_down_to_the_cable_runs_the_physics_near_it(
    sim: PybulletBackend, world: SimWorld, kin: YumiKinematics, cfg: RobotConfig, cell: CellConfig
) -> None:
    """Down beside the cable to push height (fingertips 1.5 mm above the table), then across
    it: the fingers push the cable, so the last part of the descent and the whole crossing
    are simulated."""
    z = cell.table.surface_z_m + cfg.floor.push_height_m + cfg.skills.push_clearance_m
    down = _move_to(kin, cfg, kin.arm_joints("right"), (0.30, -0.1, z + 0.02))
    assert sim.execute(down).ok
    down = plan_line_move(kin, "right", (0.30, -0.1, z), cfg, start=down.goal, contact=True)
    assert down.trajectory is not None, down.reason
    skipped_above = sim.skipped_s
    assert sim.execute(down.trajectory).ok
    skipped_down = sim.skipped_s
    assert skipped_down - skipped_above < 0.5 * down.trajectory.duration_s
    before = world.cable_points(0)
    across = plan_line_move(
        kin, "right", (0.50, -0.1, z), cfg, start=down.trajectory.goal, contact=True
    )
    assert across.trajectory is not None, across.reason
    sim.execute(across.trajectory)  # the cable may stop the arm; it is pushed either way
    assert sim.skipped_s == pytest.approx(skipped_down)  # nothing skipped while touching
    moved = np.linalg.norm(world.cable_points(0)[:, :2] - before[:, :2], axis=1)
    assert moved.max() > 0.01


def test_an_object_dropped_while_the_robot_is_away_still_falls(
    sim: PybulletBackend, world: SimWorld, cell: CellConfig
) -> None:
    sim.step(0.3)
    assert sim.skipped_s > 0.1  # the idle world rests
    obj = world.drop_object(ObjectSpec("box", 0.4, 0.0, 0.3, (0.05, 0.04), 0.02, (0.6, 0.8, 0.6)))
    z0 = world.object_pose(obj)[0][2]
    sim.step(1.0)
    z1 = world.object_pose(obj)[0][2]
    top = cell.table.surface_z_m + cell.cable.diameter_m
    assert z1 < z0 - 0.005
    assert top - 0.001 < z1 - 0.01 < top + 0.004  # lying on the cable


def test_a_clearance_of_zero_runs_the_physics_in_every_step(
    sim: PybulletBackend, kin: YumiKinematics, cfg: RobotConfig, cell: CellConfig
) -> None:
    sim.free_space_clearance_m = 0.0
    traj = _move_to(kin, cfg, kin.arm_joints("right"), (0.45, -0.1, cell.table.surface_z_m + 0.12))
    assert sim.execute(traj).ok
    sim.step(0.3)
    assert sim.skipped_s == 0.0


def test_a_gripper_opens_in_free_space_at_the_finger_speed(
    sim: PybulletBackend, kin: YumiKinematics, cfg: RobotConfig, cell: CellConfig
) -> None:
    traj = _move_to(kin, cfg, kin.arm_joints("right"), (0.45, -0.1, cell.table.surface_z_m + 0.12))
    assert sim.execute(traj).ok
    skipped, t0 = sim.skipped_s, sim.now_s()
    assert sim.set_gripper("right", 0.02).ok
    took = sim.now_s() - t0
    assert sim.skipped_s - skipped == pytest.approx(took)
    assert took == pytest.approx(0.02 / sim.finger_speed_m_s, abs=0.02)
    assert sim.gripper_state()["right"] == pytest.approx(0.02, abs=sim.gripper_tolerance_m)


def _hand_frame_pose(sim: PybulletBackend, world: SimWorld, arm: str, body: int) -> np.ndarray:
    """Where ``body`` lies in the frame of ``arm``'s hand: (x, y, z, qx, qy, qz, qw)."""
    c = world.client
    hand = p.getJointInfo(world.robot, sim._finger_idx[arm][0], physicsClientId=c)[16]
    state = p.getLinkState(world.robot, hand, computeForwardKinematics=True, physicsClientId=c)
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
    rel = p.multiplyTransforms(*p.invertTransform(state[4], state[5]), pos, orn)
    return np.array([*rel[0], *rel[1]])


def _run(sim: PybulletBackend, steps) -> None:
    """Send a plan's steps one by one (arm motions and gripper commands), each ending well."""
    for step in steps:
        if isinstance(step, GripperCommand):
            assert sim.set_gripper(step.arm, step.opening_m).ok
        else:
            assert sim.execute(step).ok


def test_a_box_carried_high_above_the_cable_passes_without_physics_in_the_fingers(
    sim: PybulletBackend, world: SimWorld, kin: YumiKinematics, cfg: RobotConfig, cell: CellConfig
) -> None:
    """Pick and place of a box beside the cable, step by step: the carry high above the
    cable passes almost all without physics, the box staying where the fingers hold it and
    the cable where it lies; let go, the box falls under physics and lies on the table at
    the drop point."""
    height = 0.025
    box = world.drop_object(
        ObjectSpec("box", 0.28, -0.15, 0.3, (0.04, 0.03), height, (0.8, 0.5, 0.5))
    )
    world.settle()
    start, _ = world.object_pose(box)
    drop = np.array([0.22, -0.35])
    plan = PickAndPlace(kin, cfg).plan(start[:2], 0.3 + np.pi / 2, height, drop, arm="right")
    assert plan.ok, plan.outcome.message
    carry = plan.steps[5]
    assert isinstance(carry, JointTrajectory) and not carry.contact
    _run(sim, plan.steps[:5])
    in_hand = _hand_frame_pose(sim, world, "right", box.body)
    cable = world.cable_points(0)
    skipped = sim.skipped_s
    assert sim.execute(carry).ok
    assert sim.skipped_s - skipped > 0.8 * carry.duration_s
    np.testing.assert_allclose(_hand_frame_pose(sim, world, "right", box.body), in_hand, atol=1e-4)
    assert np.linalg.norm(world.cable_points(0) - cable, axis=1).max() < 5e-4
    _run(sim, plan.steps[6:])
    sim.step(0.5)
    final, _ = world.object_pose(box)
    assert np.linalg.norm(final[:2] - drop) < 0.01, final
    assert final[2] == pytest.approx(cell.table.surface_z_m + height / 2, abs=0.003)


def test_fingers_closed_on_nothing_held_keep_the_physics_on(
    sim: PybulletBackend, kin: YumiKinematics, cfg: RobotConfig, cell: CellConfig
) -> None:
    """A grip on no foreground object (fingers closed on each other: stalled, holding
    nothing the backend can carry) does not count as free space."""
    traj = _move_to(kin, cfg, kin.arm_joints("right"), (0.45, -0.1, cell.table.surface_z_m + 0.12))
    assert sim.execute(traj).ok
    sim._grip("right")
    skipped = sim.skipped_s
    back = _move_to(kin, cfg, traj.goal, (0.40, -0.2, cell.table.surface_z_m + 0.12))
    assert sim.execute(back).ok
    assert sim.skipped_s == skipped
