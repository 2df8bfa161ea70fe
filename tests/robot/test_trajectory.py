"""Joint-space and straight-line moves (app/robot/trajectory.py): sampled densely, they keep
every limit, start and end where asked, and the line keeps within its deviation tolerance."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.robot.kinematics import KinematicsError, YumiKinematics, rotation_angle
from app.robot.robot_config import RobotConfig
from app.robot.trajectory import (
    JointTrajectory,
    joint_motion_limits,
    plan_joint_move,
    plan_line_move,
)

# 0.5 ms samples: dense enough that finite differences see the profile's true extremes
DENSE_S = 0.0005
SLACK = 1 + 1e-6


@pytest.fixture
def dense(cfg: RobotConfig) -> RobotConfig:
    return dataclasses.replace(cfg, control_period_s=DENSE_S)


def assert_within_limits(traj: JointTrajectory, cfg: RobotConfig) -> None:
    """Sampled and finite-difference velocity, acceleration and jerk within the config's."""
    v_lim, a_lim, j_lim = joint_motion_limits(cfg)
    dt = np.diff(traj.times_s)[:, None]
    assert np.all(np.abs(traj.velocities_rad_s) <= v_lim * SLACK)
    assert np.all(np.abs(traj.accelerations_rad_s2) <= a_lim * SLACK)
    assert np.all(np.abs(np.diff(traj.positions_rad, axis=0)) / dt <= v_lim * SLACK)
    assert np.all(np.abs(np.diff(traj.velocities_rad_s, axis=0)) / dt <= a_lim * SLACK)
    assert np.all(np.abs(np.diff(traj.accelerations_rad_s2, axis=0)) / dt <= j_lim * SLACK)


def random_goals(kin: YumiKinematics, arm: str, n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lower, upper = kin.joint_limits(arm)
    return [
        np.clip(kin.nominal(arm) + rng.normal(scale=0.6, size=7), lower, upper) for _ in range(n)
    ]


@pytest.mark.parametrize("arm", ["left", "right"])
def test_joint_moves_keep_their_limits_and_end_where_asked(
    kin: YumiKinematics, dense: RobotConfig, arm: str
) -> None:
    for goal in random_goals(kin, arm, 4, seed=1):
        result = plan_joint_move(kin, arm, goal, dense)
        assert result.success and result.reason == ""
        traj = result.trajectory
        assert traj is not None and traj.arm == arm and not traj.contact
        assert np.array_equal(traj.start, kin.arm_joints(arm))
        assert np.allclose(traj.goal, goal, atol=1e-9)
        assert np.allclose(traj.velocities_rad_s[[0, -1]], 0, atol=1e-9)
        assert np.allclose(np.diff(traj.times_s), DENSE_S)
        assert_within_limits(traj, dense)
        tcp = kin.tcp_positions(arm, traj.positions_rad)
        speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / DENSE_S
        assert speed.max() <= dense.cartesian.tcp_speed_limit_m_s


def test_joint_moves_slow_down_for_the_tcp_speed_limit(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    slow = dataclasses.replace(
        cfg,
        cartesian=dataclasses.replace(cfg.cartesian, tcp_speed_limit_m_s=0.05, line_speed_m_s=0.05),
    )
    goal = random_goals(kin, "right", 1, seed=4)[0]
    fast = plan_joint_move(kin, "right", goal, cfg).trajectory
    limited = plan_joint_move(kin, "right", goal, slow).trajectory
    assert fast is not None and limited is not None
    assert limited.duration_s > 2 * fast.duration_s
    tcp = kin.tcp_positions("right", limited.positions_rad)
    assert (np.linalg.norm(np.diff(tcp, axis=0), axis=1) / cfg.control_period_s).max() <= 0.05


def test_joint_moves_sample_at_the_control_period(kin: YumiKinematics, cfg: RobotConfig) -> None:
    traj = plan_joint_move(kin, "left", random_goals(kin, "left", 1, seed=2)[0], cfg).trajectory
    assert traj is not None
    assert traj.times_s[0] == 0.0
    assert np.allclose(np.diff(traj.times_s), cfg.control_period_s)
    assert traj.duration_s < traj.times_s[-2] + cfg.control_period_s + 1e-12


def test_a_move_to_where_the_arm_is_is_one_sample(kin: YumiKinematics, cfg: RobotConfig) -> None:
    joint = plan_joint_move(kin, "right", kin.arm_joints("right"), cfg).trajectory
    line = plan_line_move(kin, "right", kin.tcp_pose("right").position, cfg).trajectory
    for traj in (joint, line):
        assert traj is not None and traj.n_samples == 1
        assert np.array_equal(traj.start, kin.arm_joints("right"))


def test_joint_moves_outside_the_limits_are_refused(kin: YumiKinematics, cfg: RobotConfig) -> None:
    goal = kin.nominal("left")
    goal[3] = 2.0  # joint 3 (chain index 3) stops at 1.396 rad
    result = plan_joint_move(kin, "left", goal, cfg)
    assert not result.success and result.trajectory is None
    assert "goal of yumi_joint_3_l is 2.0000 rad, outside its limits" in result.reason
    with pytest.raises(KinematicsError, match="7 finite joint values"):
        plan_joint_move(kin, "left", goal[:5], cfg)


def line_from(kin: YumiKinematics, arm: str, start_xyz, yaw: float) -> np.ndarray:
    result = kin.solve_ik(arm, start_xyz, yaw)
    assert result.success and result.q is not None
    kin.set_arm_joints(arm, result.q)
    return result.q


@pytest.mark.parametrize(
    ("arm", "start", "goal", "yaw"),
    [
        ("right", (0.30, -0.30, 0.205), (0.45, -0.15, 0.205), 0.8),
        ("right", (0.40, -0.10, 0.25), (0.25, -0.25, 0.25), -2.0),
        ("left", (0.25, 0.15, 0.205), (0.45, 0.25, 0.205), 2.5),
        ("left", (0.35, 0.20, 0.30), (0.35, 0.20, 0.206), 0.0),
    ],
)
def test_line_moves_stay_on_the_line(
    kin: YumiKinematics, dense: RobotConfig, arm: str, start, goal, yaw: float
) -> None:
    q0 = line_from(kin, arm, start, yaw)
    result = plan_line_move(kin, arm, goal, dense, contact=True)
    assert result.success, result.reason
    traj = result.trajectory
    assert traj is not None and traj.contact
    assert np.array_equal(traj.start, q0)
    assert np.allclose(np.diff(traj.times_s), DENSE_S)
    assert_within_limits(traj, dense)

    p0, p1 = kin.tcp_pose(arm, q0).position, np.array(goal)
    tcp = kin.tcp_positions(arm, traj.positions_rad)
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    along = (tcp - p0) @ u
    off_line = np.linalg.norm((tcp - p0) - along[:, None] * u, axis=1)
    assert off_line.max() <= dense.cartesian.line_deviation_tolerance_m
    assert result.line_deviation_m is not None and result.line_deviation_m <= 1e-3
    assert np.all(np.diff(along) >= -1e-6)  # forward only
    assert np.linalg.norm(tcp[-1] - p1) < dense.ik.position_tolerance_m + 1e-9
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / DENSE_S
    assert speed.max() <= dense.cartesian.line_speed_m_s * 1.01
    rotation0 = kin.tcp_pose(arm, q0).rotation
    turn = max(
        rotation_angle(rotation0, kin.tcp_pose(arm, q).rotation) for q in traj.positions_rad[::50]
    )
    assert turn < np.radians(0.5)


def test_line_moves_beyond_the_deviation_tolerance_are_refused(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    """Waypoints 5 cm apart on a 10 cm line leave the spline between them off the line by
    more than a 10 micrometre tolerance."""
    coarse = dataclasses.replace(
        cfg,
        cartesian=dataclasses.replace(
            cfg.cartesian, line_waypoint_spacing_m=0.05, line_deviation_tolerance_m=1e-5
        ),
    )
    line_from(kin, "right", (0.30, -0.30, 0.25), 0.8)
    result = plan_line_move(kin, "right", (0.40, -0.22, 0.25), coarse)
    assert not result.success
    assert "the TCP leaves the line by" in result.reason and "tolerance 0.01 mm" in result.reason
    assert result.line_deviation_m is not None and result.line_deviation_m > 1e-5


def test_line_moves_out_of_reach_are_refused(kin: YumiKinematics, cfg: RobotConfig) -> None:
    line_from(kin, "right", (0.45, -0.20, 0.25), 0.0)
    result = plan_line_move(kin, "right", (0.95, -0.20, 0.25), cfg)
    assert not result.success and result.trajectory is None
    assert "along the line" in result.reason
