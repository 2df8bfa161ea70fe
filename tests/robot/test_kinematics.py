"""YumiKinematics (app/robot/kinematics.py): joint orders, FK, and IK tested by
forward-then-inverse round trips over the workspace; unreachable targets are refused
with a reason, never an exception."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from app.errors import TraceError
from app.robot.kinematics import (
    ARMS,
    KinematicsError,
    YumiKinematics,
    chain_to_controller,
    controller_to_chain,
    gripper_down_rotation,
    rotation_angle,
    segment_distances,
)
from app.robot.robot_config import RobotConfig

MM = 1e-3
DEG = np.pi / 180


def test_controller_and_chain_orders_map_both_ways() -> None:
    controller = np.arange(1.0, 8.0)
    chain = controller_to_chain(controller)
    assert chain.tolist() == [1, 2, 7, 3, 4, 5, 6]
    assert chain_to_controller(chain).tolist() == controller.tolist()
    many = np.random.default_rng(0).normal(size=(5, 7))
    assert np.array_equal(chain_to_controller(controller_to_chain(many)), many)
    with pytest.raises(KinematicsError, match="7 joint values"):
        controller_to_chain([1.0, 2.0])


def test_joint_names_are_in_chain_order(kin: YumiKinematics) -> None:
    assert kin.joint_names("right") == tuple(f"yumi_joint_{k}_r" for k in (1, 2, 7, 3, 4, 5, 6))
    assert kin.joint_names("left")[2] == "yumi_joint_7_l"


def test_gripper_down_rotation_points_z_down_and_x_at_the_yaw() -> None:
    r = gripper_down_rotation(np.pi / 6)
    assert np.allclose(r @ r.T, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
    assert np.allclose(r[:, 2], [0, 0, -1])
    assert np.allclose(r[:, 0], [np.cos(np.pi / 6), np.sin(np.pi / 6), 0])


def test_nominal_posture_is_a_safe_home(kin: YumiKinematics, cfg: RobotConfig) -> None:
    ws = cfg.workspace
    for arm in ARMS:
        pose = kin.tcp_pose(arm)
        x, y, z = pose.position
        assert ws.x_min_m <= x <= ws.x_max_m and ws.y_min_m <= y <= ws.y_max_m
        assert cfg.free_floor_z_m < z <= ws.z_max_m
        assert pose.rotation[:, 2] @ [0, 0, -1] > np.cos(5 * DEG)
        lower, upper = kin.joint_limits(arm)
        assert np.all((lower < kin.nominal(arm)) & (kin.nominal(arm) < upper))
    assert kin.tcp_pose("right").position[1] < 0 < kin.tcp_pose("left").position[1]
    gap = kin.geometry(kin.arm_joints("left"), kin.arm_joints("right")).arm_distances()
    assert gap[0] > cfg.collision.min_arm_distance_m


def _check_solution(kin: YumiKinematics, arm: str, q: np.ndarray, position, rotation) -> None:
    lower, upper = kin.joint_limits(arm)
    assert np.all((q >= lower) & (q <= upper))
    pose = kin.tcp_pose(arm, q)
    assert np.linalg.norm(pose.position - position) < 1 * MM
    assert rotation_angle(pose.rotation, rotation) < 1 * DEG


def test_ik_round_trips_over_the_workspace(kin: YumiKinematics, cfg: RobotConfig) -> None:
    """A grid over the whole footprint (its corners and its far edge included), gripper down
    at six yaws, from the contact floor to the top: the arm on the target's side, or the
    other where that one cannot reach (next to the body, past the middle)."""
    ws = cfg.workspace
    xs = np.linspace(ws.x_min_m, ws.x_max_m, 6)
    ys = np.linspace(ws.y_min_m, ws.y_max_m, 9)
    places = [(x, y) for x, y in itertools.product(xs, ys) if ws.holds_xy(x, y)]
    places += [tuple(corner) for corner in ws.footprint_xy_m]
    zs = (cfg.contact_floor_z_m, (cfg.contact_floor_z_m + ws.z_max_m) / 2, ws.z_max_m)
    yaws = np.arange(6) * np.pi / 3
    solved = 0
    targets = [(x, y, z, yaw) for (x, y), z, yaw in itertools.product(places, zs, yaws)]
    for x, y, z, yaw in targets:
        position = np.array([x, y, z])
        for arm in ("right", "left") if y <= 0 else ("left", "right"):
            result = kin.solve_ik(arm, position, yaw, q_start=kin.nominal(arm))
            if result.success:
                assert result.q is not None and result.reason == ""
                _check_solution(kin, arm, result.q, position, gripper_down_rotation(yaw))
                solved += 1
                break
    assert solved >= 0.99 * len(targets)


@pytest.mark.parametrize("arm", ARMS)
def test_ik_round_trips_from_sampled_joints(
    kin: YumiKinematics, cfg: RobotConfig, arm: str
) -> None:
    """FK of random postures around the nominal one (any TCP orientation, the TCP above the
    table: IK refuses targets under it), then IK of that pose from the nominal."""
    rng = np.random.default_rng(11)
    lower, upper = kin.joint_limits(arm)
    poses = []
    while len(poses) < 60:
        q = np.clip(kin.nominal(arm) + rng.normal(scale=0.4, size=7), lower, upper)
        pose = kin.tcp_pose(arm, q)
        if pose.position[2] >= cfg.table.surface_z_m:
            poses.append(pose)
    solved = 0
    for pose in poses:
        result = kin.solve_pose_ik(arm, pose.position, pose.rotation)
        if result.success:
            assert result.q is not None
            _check_solution(kin, arm, result.q, pose.position, pose.rotation)
            solved += 1
    assert solved >= 0.99 * len(poses)


def test_ik_pulls_towards_the_nominal_elbow(kin: YumiKinematics, cfg: RobotConfig) -> None:
    """From a start off the nominal posture, the null-space pull lands nearer to it than the
    same IK without the pull."""
    no_pull = YumiKinematics(
        dataclasses.replace(cfg, ik=dataclasses.replace(cfg.ik, nullspace_gain=0.0))
    )
    for arm in ARMS:
        pose = kin.tcp_pose(arm)
        start = kin.nominal(arm) + 0.3
        pulled = kin.solve_pose_ik(arm, pose.position, pose.rotation, q_start=start)
        free = no_pull.solve_pose_ik(arm, pose.position, pose.rotation, q_start=start)
        assert pulled.q is not None and free.q is not None
        off_pulled = np.linalg.norm(pulled.q - kin.nominal(arm))
        off_free = np.linalg.norm(free.q - kin.nominal(arm))
        assert off_pulled < 0.5 * off_free


def test_ik_warm_starts_from_the_current_joints_and_leaves_them(kin: YumiKinematics) -> None:
    first = kin.solve_ik("right", [0.40, -0.25, 0.26], 0.5)
    assert first.success and first.q is not None
    kin.set_arm_joints("right", first.q)
    before = kin.q
    nearby = kin.solve_ik("right", [0.405, -0.25, 0.26], 0.5)
    assert nearby.success and nearby.q is not None
    assert np.abs(nearby.q - first.q).max() < 0.05  # the same branch, a small step
    assert nearby.iterations < first.iterations
    assert np.array_equal(kin.q, before)


@pytest.mark.parametrize(
    ("position", "expected"),
    [
        ((1.5, 0.0, 0.3), "target outside the reach of the right arm"),
        ((0.0, -1.2, 0.5), "target outside the reach of the right arm"),
        ((0.35, -0.2, 0.15), "50 mm below the table top"),
        ((0.35, -0.2, -0.4), "below the table top"),
        ((0.76, -0.05, 0.21), "did not converge"),
    ],
)
def test_unreachable_targets_fail_with_a_reason(
    kin: YumiKinematics, position: tuple[float, float, float], expected: str
) -> None:
    result = kin.solve_ik("right", position, 0.0)
    assert not result.success and result.q is None
    assert expected in result.reason


def test_malformed_requests_raise_domain_errors(kin: YumiKinematics) -> None:
    with pytest.raises(KinematicsError, match=r"unknown arm 'middle'.*'left', 'right'"):
        kin.solve_ik("middle", [0.3, 0.0, 0.3], 0.0)
    with pytest.raises(KinematicsError, match="3 finite values"):
        kin.solve_ik("left", [0.3, np.nan, 0.3], 0.0)
    with pytest.raises(KinematicsError, match="yaw must be finite"):
        kin.solve_ik("left", [0.3, 0.1, 0.3], np.inf)
    with pytest.raises(KinematicsError, match="7 finite joint values"):
        kin.set_arm_joints("left", [0.0] * 6)
    with pytest.raises(KinematicsError, match="finger opening"):
        kin.set_gripper_opening("left", 0.03)
    assert issubclass(KinematicsError, TraceError)


def test_gripper_opening_moves_both_fingers(kin: YumiKinematics) -> None:
    kin.set_gripper_opening("left", 0.02)
    assert kin.gripper_opening("left") == pytest.approx(0.02)
    assert kin.gripper_opening("right") == 0.0
    assert np.count_nonzero(kin.q == 0.02) == 2  # the finger and its mimic


def test_a_model_without_a_tcp_frame_names_its_frames(cfg: RobotConfig, tmp_path: Path) -> None:
    urdf = Path(cfg.urdf_file).read_text(encoding="utf-8").replace("gripper_l_tcp", "gripper_l_tip")
    path = tmp_path / "yumi.urdf"
    path.write_text(urdf, encoding="utf-8")
    with pytest.raises(
        KinematicsError, match=r"no frame 'gripper_l_tcp'; its frames: .*gripper_l_tip"
    ):
        YumiKinematics(dataclasses.replace(cfg, urdf_file=str(path)))


def test_segment_distances() -> None:
    o = np.zeros(3)
    x = np.array([1.0, 0, 0])
    # crossing at right angles, 0.5 apart in z
    assert segment_distances(
        o, x, np.array([0.5, -1, 0.5]), np.array([0.5, 1, 0.5])
    ) == pytest.approx(0.5)
    # parallel, overlapping, 0.2 apart
    assert segment_distances(
        o, x, np.array([0.5, 0.2, 0]), np.array([2.0, 0.2, 0])
    ) == pytest.approx(0.2)
    # end to end along a line
    assert segment_distances(o, x, np.array([1.5, 0, 0]), np.array([3.0, 0, 0])) == pytest.approx(
        0.5
    )
    # closest between an end point and an interior point
    assert segment_distances(
        o, x, np.array([2.0, 1.0, 0]), np.array([2.0, -1.0, 0])
    ) == pytest.approx(1.0)


def test_arms_apart_at_home_and_touching_when_crossed(kin: YumiKinematics) -> None:
    home = kin.geometry(kin.arm_joints("left"), kin.arm_joints("right")).arm_distances()[0]
    reach = kin.solve_ik("right", kin.tcp_pose("left").position + [0, 0, 0.05], np.pi)
    assert reach.success and reach.q is not None
    crossed = kin.geometry(kin.arm_joints("left"), reach.q).arm_distances()[0]
    assert home > 0.1 and crossed < 0.0
