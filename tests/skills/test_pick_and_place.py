"""Declutter: grasp across the short side, lift, carry to the drop point, release, home."""

from __future__ import annotations

import numpy as np
import pytest

from app.backends.backend import ExecutionStatus
from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig
from skills.pick_and_place import PickAndPlace
from skills.sequence import GripperCommand
from tests.skills.conftest import assert_chained_and_gated


@pytest.mark.parametrize(
    ("centre", "angle", "drop", "arm"),
    [((0.35, 0.25), 0.4, (0.2, 0.4), "left"), ((0.4, -0.2), -1.0, (0.18, -0.42), "right")],
)
def test_pick_and_place_plans_a_gated_sequence(
    kin: YumiKinematics,
    cfg: RobotConfig,
    centre: tuple[float, float],
    angle: float,
    drop: tuple[float, float],
    arm: str,
) -> None:
    height = 0.04
    plan = PickAndPlace(kin, cfg).plan(centre, angle, height, drop)
    assert_chained_and_gated(plan, kin, cfg)
    assert plan.arm == arm
    grippers = [s.opening_m for s in plan.steps if isinstance(s, GripperCommand)]
    assert grippers == [0.025, 0.0, 0.025]
    _, down, lift, carry, _ = plan.trajectories
    grasp = kin.tcp_pose(arm, down.goal)
    np.testing.assert_allclose(
        grasp.position, [*centre, cfg.table.surface_z_m + height / 2], atol=1e-3
    )
    # fingers close across the short side: their opening direction along it
    assert abs(grasp.rotation[:2, 0] @ [np.cos(angle), np.sin(angle)]) == pytest.approx(1, abs=1e-3)
    lifted = kin.tcp_pose(arm, lift.goal).position
    assert lifted[2] - grasp.position[2] >= height
    released = kin.tcp_pose(arm, carry.goal).position
    np.testing.assert_allclose(released, [*drop, lifted[2]], atol=1e-3)
    # The object is carried along a straight line at the lift height, never lower.
    start, end = lifted, released
    axis = (end - start) / np.linalg.norm(end - start)
    for q in carry.positions_rad:
        p = kin.tcp_pose(arm, q).position - start
        assert np.linalg.norm(p - (p @ axis) * axis) <= cfg.cartesian.line_deviation_tolerance_m


def test_pick_and_place_executes_through_the_gate(
    kin: YumiKinematics, cfg: RobotConfig, gated: GatedBackend, fake: FakeBackend
) -> None:
    skill = PickAndPlace(kin, cfg)
    plan = skill.plan((0.35, 0.25), 0.4, 0.04, (0.2, 0.4))
    assert skill.execute(gated, plan).ok
    assert fake.motions == list(plan.trajectories)
    assert fake.gripper_commands == [("left", 0.025), ("left", 0.0), ("left", 0.025)]


def test_drop_outside_the_workspace_is_refused(
    kin: YumiKinematics, cfg: RobotConfig, gated: GatedBackend, fake: FakeBackend
) -> None:
    skill = PickAndPlace(kin, cfg)
    plan = skill.plan((0.35, 0.25), 0.4, 0.04, (0.35, cfg.workspace.y_max_m + 0.05))
    assert not plan.ok and plan.steps == ()
    assert "carry" in plan.outcome.message and "workspace" in plan.outcome.message
    assert skill.execute(gated, plan) == plan.outcome
    assert fake.motions == [] and fake.gripper_commands == []


def test_unreachable_object_and_bad_height(kin: YumiKinematics, cfg: RobotConfig) -> None:
    skill = PickAndPlace(kin, cfg)
    far = skill.plan((1.3, 0.0), 0.0, 0.04, (0.2, 0.4))
    assert far.outcome.status is ExecutionStatus.PLANNING_FAILURE and far.steps == ()
    flat = skill.plan((0.35, 0.25), 0.0, 0.0, (0.2, 0.4))
    assert flat.outcome.status is ExecutionStatus.PRECONDITION_FAILURE


@pytest.mark.parametrize(("centre", "arm"), [((0.35, 0.25), "left"), ((0.4, -0.2), "right")])
def test_each_arm_carries_to_its_own_drop_point(
    kin: YumiKinematics, cfg: RobotConfig, centre: tuple[float, float], arm: str
) -> None:
    drops = {"left": (0.2, 0.4), "right": (0.18, -0.42)}
    plan = PickAndPlace(kin, cfg).plan(centre, 0.4, 0.04, drops)
    assert_chained_and_gated(plan, kin, cfg)
    assert plan.arm == arm
    released = kin.tcp_pose(arm, plan.trajectories[3].goal).position
    np.testing.assert_allclose(released[:2], drops[arm], atol=1e-3)
