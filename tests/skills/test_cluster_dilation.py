"""Cluster Dilation: down at p*, open, half a turn and back at push height, lift with the fingers
open, close above the cables, home."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.backends.backend import ExecutionStatus
from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.perception.dilation_plan import DilationPlan
from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig
from skills.cluster_dilation import WRIST_JOINT, ClusterDilation
from skills.sequence import GripperCommand
from tests.skills.conftest import AffineProjection, assert_chained_and_gated


def dilation_plan(projection: AffineProjection, x: float, y: float) -> DilationPlan:
    px = projection.table_to_pixel(x, y)
    return DilationPlan(
        center_xy=(px[0] + 10.0, px[1]),
        point_xy=px,
        clearance_px=25.0,
        region_area_px2=2000.0,
        open_threshold_px=12.0,
        distance_px=10.0,
    )


def yaw_of(rotation: np.ndarray) -> float:
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


@pytest.mark.parametrize(("x", "y", "arm"), [(0.35, 0.3, "left"), (0.3, -0.15, "right")])
def test_dilation_turns_the_open_gripper_at_push_height(
    kin: YumiKinematics,
    cfg: RobotConfig,
    projection: AffineProjection,
    x: float,
    y: float,
    arm: str,
) -> None:
    skill = ClusterDilation(kin, cfg)
    plan = skill.plan(dilation_plan(projection, x, y), projection)
    assert_chained_and_gated(plan, kin, cfg)
    assert plan.arm == arm
    kinds = ["g" if isinstance(s, GripperCommand) else "m" for s in plan.steps]
    # the gripper closes only once it is up, above the cables: it pinches none
    assert kinds == ["g", "m", "m", "g", "m", "m", "m", "g", "m"]
    grippers = [s.opening_m for s in plan.steps if isinstance(s, GripperCommand)]
    assert grippers == [0.0, 0.025, 0.0]
    _, down, turn, back, lift, _ = plan.trajectories
    assert [t.contact for t in plan.trajectories] == [False, True, True, True, True, False]
    # down at p*, at the push height
    bottom = kin.tcp_pose(arm, down.goal)
    np.testing.assert_allclose(bottom.position[:2], [x, y], atol=1e-3)
    assert bottom.position[2] == pytest.approx(skill.push_z_m, abs=1e-3)
    # half a turn of the wrist and back, the fingertips staying where they are
    turned = kin.tcp_pose(arm, turn.goal)
    assert abs(turn.goal[WRIST_JOINT] - turn.start[WRIST_JOINT]) == pytest.approx(np.pi)
    twist = np.angle(np.exp(1j * (yaw_of(turned.rotation) - yaw_of(bottom.rotation))))
    assert abs(twist) == pytest.approx(np.pi, abs=1e-3)
    np.testing.assert_allclose(back.goal, down.goal, atol=1e-12)
    for traj in (turn, back):
        tcp = kin.tcp_positions(arm, traj.positions_rad)
        assert np.linalg.norm(tcp - bottom.position, axis=1).max() < 1e-3
    assert kin.tcp_pose(arm, lift.goal).position[2] == pytest.approx(skill.approach_z_m, abs=1e-3)


def test_a_dilation_with_no_turn_opens_the_fingers_at_p_star_and_lifts(
    kin: YumiKinematics, cfg: RobotConfig, projection: AffineProjection
) -> None:
    no_turn = dataclasses.replace(
        cfg, skills=dataclasses.replace(cfg.skills, dilation_turn_rad=0.0)
    )
    skill = ClusterDilation(kin, no_turn)
    plan = skill.plan(dilation_plan(projection, 0.3, -0.15), projection)
    assert_chained_and_gated(plan, kin, no_turn)
    kinds = ["g" if isinstance(s, GripperCommand) else "m" for s in plan.steps]
    assert kinds == ["g", "m", "m", "g", "m", "g", "m"]
    _, down, lift, _ = plan.trajectories
    # the wrist is where it went down when the fingers lift: no turn in between
    np.testing.assert_allclose(lift.start, down.goal, atol=1e-12)
    bottom = kin.tcp_pose("right", down.goal)
    assert bottom.position[2] == pytest.approx(skill.push_z_m, abs=1e-3)
    assert kin.tcp_pose("right", lift.goal).position[2] == pytest.approx(
        skill.approach_z_m, abs=1e-3
    )


def test_dilation_executes_through_the_gate(
    kin: YumiKinematics,
    cfg: RobotConfig,
    projection: AffineProjection,
    gated: GatedBackend,
    fake: FakeBackend,
) -> None:
    skill = ClusterDilation(kin, cfg)
    plan = skill.plan(dilation_plan(projection, 0.35, 0.3), projection)
    outcome = skill.execute(gated, plan)
    assert outcome.ok, outcome.message
    assert fake.motions == list(plan.trajectories)
    assert fake.gripper_commands == [("left", 0.0), ("left", 0.025), ("left", 0.0)]


def test_unreachable_dilation_is_refused_and_nothing_is_sent(
    kin: YumiKinematics,
    cfg: RobotConfig,
    projection: AffineProjection,
    gated: GatedBackend,
    fake: FakeBackend,
) -> None:
    """Out past the far edge, and beyond a cut corner of the footprint (inside the box of its
    bounds): refused before any IK, saying where p* lies."""
    skill = ClusterDilation(kin, cfg)
    for x, y in ((1.2, 0.1), (0.60, -0.45)):
        plan = skill.plan(dilation_plan(projection, x, y), projection)
        assert not plan.ok and plan.steps == ()
        assert plan.outcome.status is ExecutionStatus.PRECONDITION_FAILURE
        assert f"p* lies at ({x:.3f}, {y:.3f}) m on the table, outside the workspace" in (
            plan.outcome.message
        )
        assert plan.outcome.message.endswith("less the corners beyond the arms' reach)")
        assert skill.execute(gated, plan).status is ExecutionStatus.PRECONDITION_FAILURE
    assert fake.motions == [] and fake.gripper_commands == []
    # where the 0.40 x 0.90 m box of earlier versions ended, the footprint goes on
    assert skill.plan(dilation_plan(projection, 0.60, 0.0), projection).ok
