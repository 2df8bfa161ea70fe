"""The safety gate (app/robot/safety_gate.py): good motions pass; each kind of bad motion is
refused with a reason naming its first offending sample; nothing is ever altered."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.safety_gate import SafetyVerdict, check_bimanual, check_motion
from app.robot.trajectory import (
    BimanualMotion,
    JointTrajectory,
    plan_joint_move,
    plan_line_move,
)

JOINT_6 = 6  # chain index of joint 6: it turns the gripper about the TCP's own axis


def planned(result) -> JointTrajectory:
    assert result.success, result.reason
    return result.trajectory


def refused_for(verdict: SafetyVerdict, kind: str, *, alone: bool = True) -> str:
    """The verdict's first reason, which must start with ``kind`` (and, ``alone``, be the
    only one)."""
    assert not verdict.ok
    assert verdict.reasons[0].startswith(kind), verdict.reasons
    if alone:
        assert len(verdict.reasons) == 1, verdict.reasons
    return verdict.reasons[0]


def at(kin: YumiKinematics, arm: str, xyz, yaw: float = np.pi) -> np.ndarray:
    """Put the arm where its TCP is at ``xyz``, gripper down, and return its joints."""
    result = kin.solve_ik(arm, xyz, yaw)
    assert result.success and result.q is not None
    kin.set_arm_joints(arm, result.q)
    return result.q


def test_good_motions_are_accepted(kin: YumiKinematics, cfg: RobotConfig) -> None:
    goal = kin.solve_ik("right", (0.45, -0.30, 0.26), 2.0)
    assert goal.q is not None
    free = planned(plan_joint_move(kin, "right", goal.q, cfg))
    assert check_motion(free, kin, cfg) == SafetyVerdict(())
    at(kin, "left", (0.30, 0.25, 0.25))
    down = planned(plan_line_move(kin, "left", (0.30, 0.25, 0.205), cfg, contact=True))
    verdict = check_motion(down, kin, cfg)
    assert verdict.ok and verdict.reasons == ()


def test_the_gate_never_alters_a_motion(kin: YumiKinematics, cfg: RobotConfig) -> None:
    traj = planned(plan_line_move(kin, "right", (0.50, -0.05, 0.30), cfg))
    kin.set_arm_joints("left", kin.nominal("left"))
    copies = {f.name: np.copy(getattr(traj, f.name)) for f in dataclasses.fields(traj)}
    state = kin.q
    check_motion(traj, kin, cfg)
    bad = dataclasses.replace(traj, times_s=traj.times_s * 0.1)
    assert not check_motion(bad, kin, cfg).ok
    for name, value in copies.items():
        assert np.array_equal(getattr(traj, name), value)
    assert np.array_equal(kin.q, state)


def test_joint_limit(kin: YumiKinematics, cfg: RobotConfig) -> None:
    """Joint 6 turned 0.02 rad past its limit; the TCP stays where it is."""
    _, upper = kin.joint_limits("right")
    goal = kin.nominal("right")
    goal[JOINT_6] = upper[JOINT_6] - 0.01
    traj = planned(plan_joint_move(kin, "right", goal, cfg))
    shifted = traj.positions_rad.copy()
    shifted[:, JOINT_6] += 0.03
    kin.set_arm_joints("right", shifted[0])
    bad = dataclasses.replace(traj, positions_rad=shifted)
    reason = refused_for(check_motion(bad, kin, cfg), "joint limit: yumi_joint_6_r at ")
    first = int(np.flatnonzero(shifted[:, JOINT_6] > upper[JOINT_6])[0])
    assert f"outside [-3.9968, 3.9968], first at sample {first} " in reason


def test_joint_velocity(kin: YumiKinematics, cfg: RobotConfig) -> None:
    """Joint 6 alone, its sampled velocities 10% over (their differences then imply too
    much acceleration as well)."""
    goal = kin.nominal("right")
    goal[JOINT_6] -= 2.0
    traj = planned(plan_joint_move(kin, "right", goal, cfg))
    bad = dataclasses.replace(traj, velocities_rad_s=traj.velocities_rad_s * 1.1)
    refused_for(check_motion(bad, kin, cfg), "joint velocity: yumi_joint_6_r", alone=False)
    # a jump between samples is seen even when the sampled velocities say nothing
    jump = traj.positions_rad.copy()
    jump[40:, JOINT_6] += 0.05
    still = dataclasses.replace(traj, positions_rad=jump)
    reason = refused_for(check_motion(still, kin, cfg), "joint velocity: yumi_joint_6_r")
    assert "first at sample 40 " in reason


def test_joint_acceleration(kin: YumiKinematics, cfg: RobotConfig) -> None:
    goal = kin.nominal("left")
    goal[JOINT_6] += 1.5
    traj = planned(plan_joint_move(kin, "left", goal, cfg))
    bad = dataclasses.replace(traj, accelerations_rad_s2=traj.accelerations_rad_s2 * 1.5)
    refused_for(check_motion(bad, kin, cfg), "joint acceleration: yumi_joint_6_l")


def test_tcp_speed(kin: YumiKinematics, cfg: RobotConfig) -> None:
    """A move planned for the shipped TCP limit, within every joint limit, is too fast for a
    cell limited to 0.1 m/s."""
    slow = dataclasses.replace(
        cfg,
        cartesian=dataclasses.replace(cfg.cartesian, tcp_speed_limit_m_s=0.1, line_speed_m_s=0.05),
    )
    goal = kin.solve_ik("right", (0.50, -0.40, 0.40), 0.0)
    assert goal.q is not None
    traj = planned(plan_joint_move(kin, "right", goal.q, cfg))
    assert check_motion(traj, kin, cfg).ok
    reason = refused_for(check_motion(traj, kin, slow), "TCP speed: ")
    assert "above the limit 0.1 m/s" in reason


def test_workspace(kin: YumiKinematics, cfg: RobotConfig) -> None:
    """Out past the far edge in the middle, and past a cut corner, where the box of the
    footprint's bounds would let it."""
    traj = planned(plan_line_move(kin, "right", (0.67, -0.05, 0.30), cfg))
    reason = refused_for(check_motion(traj, kin, cfg), "workspace: TCP at (0.65")
    assert "outside the workspace (x [0.15, 0.65], y [-0.50, 0.50] m, less the corners" in reason
    assert "z [0.2, 0.45] m)" in reason
    corner = planned(plan_line_move(kin, "right", (0.57, -0.44, 0.30), cfg))
    assert cfg.workspace.x_min_m < 0.57 < cfg.workspace.x_max_m
    refused_for(check_motion(corner, kin, cfg), "workspace: TCP at (0.5")
    inside = planned(plan_line_move(kin, "right", (0.60, -0.20, 0.30), cfg))
    assert check_motion(inside, kin, cfg).ok


def test_free_move_floor(kin: YumiKinematics, cfg: RobotConfig) -> None:
    """Down to 10 mm above the table: below the free-move floor, fine for a contact move."""
    traj = planned(plan_line_move(kin, "left", (0.35, 0.20, 0.21), cfg))
    reason = refused_for(check_motion(traj, kin, cfg), "floor: TCP at z 0.2")
    assert "mm below the free-move floor (table + 0.03 m) at z 0.2300 m" in reason
    assert check_motion(dataclasses.replace(traj, contact=True), kin, cfg).ok


def test_contact_move_below_the_push_height(kin: YumiKinematics, cfg: RobotConfig) -> None:
    at(kin, "right", (0.35, -0.20, 0.25))
    traj = planned(plan_line_move(kin, "right", (0.35, -0.20, 0.2003), cfg, contact=True))
    reason = refused_for(check_motion(traj, kin, cfg), "floor: TCP at z 0.20")
    assert "mm below the push height (table + 0.001 m) at z 0.2010 m" in reason


def test_an_arm_pressed_below_the_push_height_may_climb_out_but_not_go_lower(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    low = cfg.contact_floor_z_m - 0.0002
    at(kin, "right", (0.35, -0.20, low))
    lift = planned(plan_line_move(kin, "right", (0.35, -0.20, 0.25), cfg, contact=True))
    assert kin.tcp_pose("right", lift.start).position[2] < cfg.contact_floor_z_m
    assert check_motion(lift, kin, cfg).ok
    # The same start, but a free move, or a contact move sideways at that height: refused.
    assert not check_motion(dataclasses.replace(lift, contact=False), kin, cfg).ok
    along = planned(plan_line_move(kin, "right", (0.35, -0.15, low), cfg, contact=True))
    refused_for(check_motion(along, kin, cfg), "floor: TCP at z 0.20")


def test_arm_arm_collision(kin: YumiKinematics, cfg: RobotConfig) -> None:
    """The right arm's TCP driven into the left gripper, waiting at its home."""
    left_tcp = kin.tcp_pose("left").position
    traj = planned(plan_line_move(kin, "right", left_tcp - [0, 0.05, 0], cfg))
    reason = refused_for(check_motion(traj, kin, cfg), "arm collision: the arms come within")
    assert "(minimum 0.05 m)" in reason


def test_concurrent_motions_collide_where_each_alone_would_not(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    right = planned(plan_line_move(kin, "right", (0.35, -0.02, 0.30), cfg))
    left = planned(plan_line_move(kin, "left", (0.35, 0.03, 0.30), cfg))
    assert check_motion(right, kin, cfg).ok and check_motion(left, kin, cfg).ok
    refused_for(check_motion(right, kin, cfg, concurrent=left), "arm collision")
    refused_for(check_motion(left, kin, cfg, concurrent=right), "arm collision")
    refused_for(check_motion(left, kin, cfg, concurrent=left), "concurrent motion: it moves")


def test_a_bimanual_motion_is_checked_whole(kin: YumiKinematics, cfg: RobotConfig) -> None:
    """Apart, both arms pass; converging, each is refused against the other moving; a side
    holding the wrong arm's trajectory, or one arm's fault, refuses the whole."""
    apart = BimanualMotion(
        planned(plan_line_move(kin, "left", (0.40, 0.25, 0.30), cfg)),
        planned(plan_line_move(kin, "right", (0.40, -0.25, 0.30), cfg)),
    )
    assert check_bimanual(apart, kin, cfg).ok
    left = planned(plan_line_move(kin, "left", (0.35, 0.03, 0.30), cfg))
    right = planned(plan_line_move(kin, "right", (0.35, -0.02, 0.30), cfg))
    verdict = check_bimanual(BimanualMotion(left, right), kin, cfg)
    assert not verdict.ok
    assert any(r.startswith("left arm: arm collision") for r in verdict.reasons)
    assert any(r.startswith("right arm: arm collision") for r in verdict.reasons)
    swapped = check_bimanual(BimanualMotion(apart.right, apart.left), kin, cfg)
    assert not swapped.ok and "its left trajectory moves the 'right' arm" in swapped.reasons[0]
    low = cfg.free_floor_z_m - 0.01
    under = planned(plan_line_move(kin, "right", (0.35, -0.20, low), cfg, contact=True))
    # alone the right arm's dip under the free-move floor is refused, so the pair is too
    verdict = check_bimanual(
        BimanualMotion(apart.left, dataclasses.replace(under, contact=False)), kin, cfg
    )
    assert len(verdict.reasons) == 1 and verdict.reasons[0].startswith("right arm: floor")


def test_start_away_from_the_current_joints(kin: YumiKinematics, cfg: RobotConfig) -> None:
    traj = planned(plan_line_move(kin, "right", (0.40, -0.20, 0.30), cfg))
    kin.set_arm_joints("right", kin.nominal("right") + 0.05)
    refused_for(check_motion(traj, kin, cfg), "start: the motion starts 0.050 rad")


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"positions_rad": np.full((3, 7), np.nan)}, "holds non-finite values"),
        ({"velocities_rad_s": np.zeros((2, 7))}, "velocities_rad_s has shape (2, 7)"),
        ({"times_s": np.array([0.0, 0.004, 0.004])}, "must increase by at most"),
        ({"times_s": np.array([0.0, 0.004, 0.1])}, "first at sample 2 (t = 0.100 s)"),
        ({"arm": "middle"}, "unknown arm 'middle'"),
    ],
)
def test_malformed_motions(kin: YumiKinematics, cfg: RobotConfig, change, expected: str) -> None:
    q = np.repeat(kin.arm_joints("right")[None], 3, axis=0)
    zeros = np.zeros((3, 7))
    traj = JointTrajectory("right", np.array([0.0, 0.004, 0.008]), q, zeros, zeros, False)
    assert check_motion(traj, kin, cfg).ok
    reason = refused_for(check_motion(dataclasses.replace(traj, **change), kin, cfg), "motion: ")
    assert expected in reason
