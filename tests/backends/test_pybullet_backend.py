"""The pybullet backend on a world of the table and the robot (pybullet DIRECT): joint order,
tracking, blocking, cancelling, grippers, the clock, parked captures, and the gate in front."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from app.backends.backend import ExecutionStatus, MotionOutcome
from app.backends.camera_projection import CameraTableProjection
from app.backends.factory import make_backend
from app.backends.gated_backend import GatedBackend
from app.backends.pybullet_backend import PybulletBackend
from app.robot.kinematics import ARMS, CHAIN_ORDER, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.trajectory import BimanualMotion, JointTrajectory, plan_joint_move
from app.sim.camera import Camera, load_camera_config
from app.sim.cell_config import CellConfig, load_cell_config
from app.sim.pybullet_quiet import p
from app.sim.scene_render import render
from app.sim.world import SimWorld


@pytest.fixture(scope="module")
def cell() -> CellConfig:
    return load_cell_config()


@pytest.fixture(scope="module")
def small_camera() -> Camera:
    """The calibrated camera at a quarter of its resolution (480 x 270): cheap to render."""
    return Camera(load_camera_config()).scaled(0.25)


@pytest.fixture
def world(cell: CellConfig) -> Iterator[SimWorld]:
    w = SimWorld(cell)
    w.add_robot()
    yield w
    w.close()


@pytest.fixture
def sim(world: SimWorld, small_camera: Camera, kin: YumiKinematics) -> PybulletBackend:
    """The ungated backend, both arms reset to the nominal posture."""
    return PybulletBackend(world, small_camera, joints={a: kin.arm_joints(a) for a in ARMS})


def _joint_index(world: SimWorld, name: str) -> int:
    assert world.robot is not None
    for j in range(p.getNumJoints(world.robot, physicsClientId=world.client)):
        if p.getJointInfo(world.robot, j, physicsClientId=world.client)[1].decode() == name:
            return j
    raise AssertionError(f"no joint {name}")


def _tcp(world: SimWorld, arm: str) -> np.ndarray:
    assert world.robot is not None
    link = _joint_index(world, f"gripper_{arm[0]}_tcp_joint")
    return np.array(p.getLinkState(world.robot, link, physicsClientId=world.client)[4])


def _move(kin: YumiKinematics, cfg: RobotConfig, arm: str, goal: np.ndarray) -> JointTrajectory:
    result = plan_joint_move(kin, arm, goal, cfg, start=kin.arm_joints(arm))
    assert result.trajectory is not None, result.reason
    return result.trajectory


def test_factory_makes_a_gated_pybullet_backend_at_the_kinematics_joints(
    world: SimWorld, small_camera: Camera, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    backend = make_backend("pybullet", kin=kin, cfg=cfg, world=world, camera=small_camera)
    assert isinstance(backend, GatedBackend)
    assert isinstance(backend.inner, PybulletBackend)
    for arm, q in backend.joint_state().items():
        np.testing.assert_allclose(q, kin.arm_joints(arm), atol=1e-9)


def test_a_motion_in_chain_order_drives_the_urdf_joints_by_name(
    sim: PybulletBackend, world: SimWorld, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    goal = kin.arm_joints("right")
    goal[2] += 0.3  # chain index 2 is controller joint 7
    goal[4] -= 0.2  # chain index 4 is controller joint 4
    traj = _move(kin, cfg, "right", goal)
    outcome = sim.execute(traj)
    assert outcome.ok, outcome.message
    measured = sim.joint_state()["right"]
    np.testing.assert_allclose(measured, goal, atol=sim.goal_tolerance_rad)
    state = p.getJointState(world.robot, _joint_index(world, "yumi_joint_7_r"), world.client)
    assert state[0] == pytest.approx(goal[2], abs=0.005)
    assert CHAIN_ORDER[2] == 7
    # the simulated TCP is where Pinocchio puts it for those joints
    np.testing.assert_allclose(
        _tcp(world, "right"), kin.tcp_pose("right", measured).position, atol=1e-3
    )
    np.testing.assert_allclose(sim.joint_state()["left"], kin.arm_joints("left"), atol=0.005)
    assert sim.now_s() >= traj.duration_s


def test_the_arm_tracks_its_trajectory_closely_while_it_runs(
    sim: PybulletBackend, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    goal = kin.arm_joints("left") + np.array([0.3, -0.2, 0.2, 0.2, 0.3, -0.3, 0.4])
    traj = _move(kin, cfg, "left", goal)
    assert sim.start_motion(traj).ok
    t0, worst = sim.now_s(), 0.0
    while sim.motion_status().running:
        sim.step(0.02)
        t = sim.now_s() - t0
        i = min(int(np.searchsorted(traj.times_s, t)), traj.n_samples - 1)
        worst = max(worst, float(np.abs(sim.joint_state()["left"] - traj.positions_rad[i]).max()))
    assert sim.motion_status().outcome is not None and sim.motion_status().outcome.ok
    assert worst < 0.03


def test_a_blocked_arm_ends_in_execution_failure_and_holds(
    sim: PybulletBackend, world: SimWorld, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    here = kin.tcp_pose("right").position
    half = [0.06, 0.06, 0.04]
    wall = p.createMultiBody(
        0.0,
        p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=world.client),
        -1,
        [here[0], here[1], here[2] - 0.02 - half[2]],
        physicsClientId=world.client,
    )
    assert wall >= 0
    below = kin.solve_ik("right", [here[0], here[1], 0.21], np.pi)
    assert below.q is not None
    outcome = sim.execute(_move(kin, cfg, "right", below.q))
    assert outcome.status is ExecutionStatus.EXECUTION_FAILURE
    assert "blocked" in outcome.message
    held = sim.joint_state()["right"]
    sim.step(0.5)
    np.testing.assert_allclose(sim.joint_state()["right"], held, atol=0.01)
    assert _tcp(world, "right")[2] > here[2] - 0.03


def test_a_bimanual_motion_moves_both_arms_at_once(
    sim: PybulletBackend, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    """Both arms track their trajectories in the same physics steps; the motion ends when the
    longer one has arrived, the shorter one resting at its goal meanwhile."""
    left = _move(kin, cfg, "left", kin.arm_joints("left") + [0.3, -0.2, 0.2, 0.2, 0.3, -0.3, 0.4])
    right = _move(kin, cfg, "right", kin.arm_joints("right") + [-0.1, 0.0, 0.0, 0.1, 0, 0, -0.1])
    assert right.duration_s < left.duration_s
    assert sim.start_bimanual(BimanualMotion(left, right)).ok
    assert sim.start_motion(left).status is ExecutionStatus.PRECONDITION_FAILURE
    sim.step(0.5 * right.duration_s)
    moved = {arm: np.abs(sim.joint_state()[arm] - kin.arm_joints(arm)).max() for arm in ARMS}
    assert moved["left"] > 0.05 and moved["right"] > 0.02
    sim.step(right.duration_s)
    assert sim.motion_status().running
    np.testing.assert_allclose(sim.joint_state()["right"], right.goal, atol=0.01)
    while sim.motion_status().running:
        sim.step(0.02)
    assert sim.motion_status().outcome == MotionOutcome.success()
    assert sim.now_s() >= left.duration_s
    for arm, traj in (("left", left), ("right", right)):
        np.testing.assert_allclose(sim.joint_state()[arm], traj.goal, atol=sim.goal_tolerance_rad)


def test_one_blocked_arm_fails_a_bimanual_motion_and_both_hold(
    sim: PybulletBackend, world: SimWorld, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    here = kin.tcp_pose("right").position
    half = [0.06, 0.06, 0.04]
    p.createMultiBody(
        0.0,
        p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=world.client),
        -1,
        [here[0], here[1], here[2] - 0.02 - half[2]],
        physicsClientId=world.client,
    )
    below = kin.solve_ik("right", [here[0], here[1], 0.21], np.pi)
    assert below.q is not None
    down = _move(kin, cfg, "right", below.q)
    goal = kin.arm_joints("left")
    goal[0] += 1.0
    left = _move(kin, cfg, "left", goal)
    assert sim.start_bimanual(BimanualMotion(left, down)).ok
    while sim.motion_status().running:
        sim.step(0.02)
    outcome = sim.motion_status().outcome
    assert outcome is not None and outcome.status is ExecutionStatus.EXECUTION_FAILURE
    assert "the right arm is blocked" in outcome.message
    held = sim.joint_state()
    assert abs(held["left"][0] - goal[0]) > 0.1  # stopped on its way
    sim.step(0.5)
    for arm in ARMS:
        np.testing.assert_allclose(sim.joint_state()[arm], held[arm], atol=0.01)


def test_cancel_holds_the_pose(sim: PybulletBackend, kin: YumiKinematics, cfg: RobotConfig) -> None:
    goal = kin.arm_joints("right")
    goal[0] += 0.5
    traj = _move(kin, cfg, "right", goal)
    assert sim.start_motion(traj).ok
    sim.step(0.4 * traj.duration_s)
    sim.cancel()
    status = sim.motion_status()
    assert not status.running and status.outcome is not None
    assert status.outcome.status is ExecutionStatus.CANCELLED
    stopped = sim.joint_state()["right"]
    sim.step(0.5)
    np.testing.assert_allclose(sim.joint_state()["right"], stopped, atol=0.01)
    assert abs(stopped[0] - goal[0]) > 0.1


def test_a_second_motion_or_a_gripper_command_while_one_runs_is_refused(
    sim: PybulletBackend, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    goal = kin.arm_joints("right")
    goal[0] += 0.2
    traj = _move(kin, cfg, "right", goal)
    assert sim.start_motion(traj).ok
    assert sim.start_motion(traj).status is ExecutionStatus.PRECONDITION_FAILURE
    assert sim.set_gripper("left", 0.01).status is ExecutionStatus.PRECONDITION_FAILURE


def test_set_gripper_drives_both_fingers(sim: PybulletBackend, world: SimWorld) -> None:
    outcome = sim.set_gripper("left", 0.02)
    assert outcome.ok, outcome.message
    assert sim.gripper_state()["left"] == pytest.approx(0.02, abs=1e-3)
    for name in ("gripper_l_joint", "gripper_l_joint_m"):
        state = p.getJointState(world.robot, _joint_index(world, name), world.client)
        assert state[0] == pytest.approx(0.02, abs=1e-3)
    assert sim.gripper_state()["right"] == pytest.approx(0.0, abs=1e-3)


def test_set_grippers_moves_both_grippers_in_the_time_of_one(sim: PybulletBackend) -> None:
    t0 = sim.now_s()
    assert sim.set_gripper("left", 0.02).ok
    one = sim.now_s() - t0
    t0 = sim.now_s()
    outcome = sim.set_grippers({"left": 0.0, "right": 0.02})
    both = sim.now_s() - t0
    assert outcome.ok, outcome.message
    assert sim.gripper_state()["left"] == pytest.approx(0.0, abs=1e-3)
    assert sim.gripper_state()["right"] == pytest.approx(0.02, abs=1e-3)
    assert both < 1.2 * one, (one, both)
    refused = sim.set_grippers({"left": 0.01, "middle": 0.01})
    assert refused.status is ExecutionStatus.PRECONDITION_FAILURE
    assert sim.gripper_state()["left"] == pytest.approx(0.0, abs=1e-3)  # nothing moved


def test_fingers_closing_on_an_off_centre_object_stay_mirrored_and_hold_it(
    sim: PybulletBackend, world: SimWorld
) -> None:
    assert sim.set_gripper("left", 0.02).ok
    tcp = _joint_index(world, "gripper_l_tcp_joint")
    pos, orn = p.getLinkState(world.robot, tcp, physicsClientId=world.client)[4:6]
    frame = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
    # a fixed 20 mm block between the open fingers' pads (behind the tips, along the TCP's
    # -z), 6 mm off their centre line along the opening axis (the TCP's x)
    centre = np.array(pos) + 0.006 * frame[:, 0] - 0.012 * frame[:, 2]
    half = [0.01, 0.005, 0.005]
    block = p.createMultiBody(
        0.0,
        p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=world.client),
        -1,
        centre.tolist(),
        orn,
        physicsClientId=world.client,
    )
    assert sim.set_gripper("left", 0.0).ok
    sim.step(0.2)
    fingers = [
        p.getJointState(world.robot, _joint_index(world, n), physicsClientId=world.client)[0]
        for n in ("gripper_l_joint", "gripper_l_joint_m")
    ]
    # coupled as the URDF's mimic says: one finger touches, the other stops as far open
    assert fingers[0] == pytest.approx(fingers[1], abs=1e-3)
    assert 0.003 < np.mean(fingers) < 0.02  # stopped on the block, not closed through it
    pressed = sum(
        c[9] for c in p.getContactPoints(world.robot, block, physicsClientId=world.client)
    )
    assert pressed > 10.0  # held with the grip force, not the position motor's few newtons


def test_step_advances_the_sim_clock_in_whole_physics_steps(
    sim: PybulletBackend, cell: CellConfig
) -> None:
    dt = cell.simulation.timestep_s
    t0 = sim.now_s()
    sim.step(0.25 * dt)
    assert sim.now_s() == t0
    for _ in range(3):
        sim.step(0.25 * dt)
    assert sim.now_s() == pytest.approx(t0 + dt)


def test_capture_image_parks_the_arms_for_the_picture_and_puts_them_back(
    world: SimWorld, small_camera: Camera, kin: YumiKinematics, cell: CellConfig
) -> None:
    nominal = {a: kin.arm_joints(a) for a in ARMS}
    sim = PybulletBackend(world, small_camera, joints=nominal, render_seed=5)
    with_arms = render(world, small_camera, np.random.default_rng(5))
    image = sim.capture_image()
    for arm, q in sim.joint_state().items():
        np.testing.assert_allclose(q, nominal[arm], atol=1e-12)
    parked = {
        "right": np.asarray(cell.robot.park_right_rad),
        "left": np.asarray(cell.robot.park_left_rad),
    }
    sim.reset_joints({a: q[list(np.array(CHAIN_ORDER) - 1)] for a, q in parked.items()})
    without_arms = render(world, small_camera, np.random.default_rng(5))
    np.testing.assert_array_equal(image, without_arms)
    # the nominal posture is in view: without parking the arms would be in the picture
    assert np.abs(with_arms.astype(int) - without_arms.astype(int)).max() > 50


def test_the_sim_projection_inverts_the_camera(small_camera: Camera, cell: CellConfig) -> None:
    proj = CameraTableProjection(small_camera, cell.table.surface_z_m)
    x, y = proj.pixel_to_table(proj.table_to_pixel(0.4, -0.12))
    assert (x, y) == pytest.approx((0.4, -0.12), abs=1e-9)


def test_a_motion_refused_by_the_gate_never_moves_the_sim_robot(
    sim: PybulletBackend, kin: YumiKinematics, cfg: RobotConfig
) -> None:
    gated = GatedBackend(sim, kin, cfg)
    here = kin.tcp_pose("right").position
    # a free move below the free-move floor (only contact moves may go that low)
    under = kin.solve_ik("right", [here[0], here[1], cfg.free_floor_z_m - 0.02], np.pi)
    assert under.q is not None
    traj = _move(kin, cfg, "right", under.q)
    before = sim.joint_state()
    t0 = sim.now_s()
    outcome = gated.start_motion(traj)
    assert outcome.status is ExecutionStatus.SAFETY_REFUSED
    assert not sim.motion_status().running
    sim.step(1.0)
    assert sim.now_s() > t0
    for arm, q in sim.joint_state().items():
        np.testing.assert_allclose(q, before[arm], atol=1e-3)
