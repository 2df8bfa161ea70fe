"""Divergence Push: the full sequence at push height through d, or a refusal sending nothing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.backends.backend import ExecutionStatus
from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.perception.push_plan import PushPlan
from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig
from skills.divergence_push import DivergencePush
from skills.sequence import GripperCommand, SequenceRunner
from tests.skills.conftest import AffineProjection, assert_chained_and_gated


def push_plan(
    projection: AffineProjection,
    start: tuple[float, float],
    through: tuple[float, float],
    end: tuple[float, float],
) -> PushPlan:
    s, d, e = (projection.table_to_pixel(*p) for p in (start, through, end))
    heading = np.subtract(e, s)
    direction = heading / max(float(np.linalg.norm(heading)), 1e-12)
    path = np.array([s, d, e])
    return PushPlan(
        through_xy=d,
        start_xy=s,
        end_xy=e,
        direction=(float(direction[0]), float(direction[1])),
        angle_rad=float(np.arctan2(direction[1], direction[0])),
        path=path,
        through_index=1,
        contact=(1, 1),
        start_clearance_px=20.0,
        min_clearance_px=20.0,
        gripper_clearance_px=20.0,
        approach_length_px=float(np.linalg.norm(np.subtract(d, s))),
        departure_length_px=float(np.linalg.norm(np.subtract(e, d))),
        follows_ridge=False,
    )


@pytest.mark.parametrize(
    ("start", "through", "end", "arm"),
    [
        ((0.30, 0.25), (0.35, 0.28), (0.40, 0.31), "left"),
        ((0.40, -0.20), (0.35, -0.25), (0.30, -0.30), "right"),
    ],
)
def test_push_plans_a_gated_sequence_through_d(
    kin: YumiKinematics,
    cfg: RobotConfig,
    projection: AffineProjection,
    start: tuple[float, float],
    through: tuple[float, float],
    end: tuple[float, float],
    arm: str,
) -> None:
    skill = DivergencePush(kin, cfg)
    plan = skill.plan(push_plan(projection, start, through, end), projection)
    assert_chained_and_gated(plan, kin, cfg)
    assert plan.arm == arm
    assert plan.steps[0] == GripperCommand(arm, 0.0)
    assert not any(isinstance(s, GripperCommand) for s in plan.steps[1:])
    trajs = plan.trajectories
    assert [t.contact for t in trajs] == [False, True, True, True, True, False]
    # the push: the two lines at push height, from the start through d to the end
    push = np.vstack([kin.tcp_positions(arm, t.positions_rad) for t in trajs[2:4]])
    assert np.abs(push[:, 2] - skill.push_z_m).max() <= cfg.cartesian.line_deviation_tolerance_m
    assert push[:, 2].min() >= cfg.contact_floor_z_m
    assert np.linalg.norm(push[:, :2] - through, axis=1).min() <= 1e-3
    np.testing.assert_allclose(push[0, :2], start, atol=1e-3)
    np.testing.assert_allclose(push[-1, :2], end, atol=1e-3)
    # fingers' opening direction (TCP x) across the push
    rot = kin.tcp_pose(arm, trajs[2].goal).rotation
    heading = np.subtract(end, through) / np.linalg.norm(np.subtract(end, through))
    assert abs(rot[:2, 0] @ heading) < 1e-2
    assert rot[2, 2] == pytest.approx(-1.0, abs=1e-3)


def test_push_executes_through_the_gate(
    kin: YumiKinematics,
    cfg: RobotConfig,
    projection: AffineProjection,
    gated: GatedBackend,
    fake: FakeBackend,
) -> None:
    skill = DivergencePush(kin, cfg)
    plan = skill.plan(push_plan(projection, (0.30, 0.25), (0.35, 0.28), (0.40, 0.31)), projection)
    outcome = skill.execute(gated, plan)
    assert outcome.ok, outcome.message
    assert fake.motions == list(plan.trajectories)
    assert fake.gripper_commands == [("left", 0.0)]
    np.testing.assert_allclose(fake.joint_state()["left"], kin.nominal("left"), atol=1e-9)


def test_unreachable_push_is_refused_and_nothing_is_sent(
    kin: YumiKinematics,
    cfg: RobotConfig,
    projection: AffineProjection,
    gated: GatedBackend,
    fake: FakeBackend,
) -> None:
    skill = DivergencePush(kin, cfg)
    plan = skill.plan(push_plan(projection, (1.1, 0.0), (1.15, 0.0), (1.2, 0.0)), projection)
    assert not plan.ok and plan.steps == ()
    assert plan.outcome.status is ExecutionStatus.PRECONDITION_FAILURE
    assert "outside the workspace" in plan.outcome.message
    assert skill.execute(gated, plan) == plan.outcome
    assert fake.motions == [] and fake.gripper_commands == []


def test_a_push_out_of_the_workspace_is_refused_before_planning(
    kin: YumiKinematics, cfg: RobotConfig, projection: AffineProjection
) -> None:
    """A push that would end past the far edge, or start beyond a cut corner of the footprint
    (inside the box of its bounds), is refused in one line naming the point; one out where
    the 0.40 x 0.90 m box of earlier versions ended plans."""
    skill = DivergencePush(kin, cfg)
    far = cfg.workspace.x_max_m + 0.02
    plan = skill.plan(push_plan(projection, (0.50, 0.05), (0.55, 0.05), (far, 0.05)), projection)
    assert plan.outcome.status is ExecutionStatus.PRECONDITION_FAILURE and plan.steps == ()
    assert plan.outcome.message.startswith("the push's path lies at (0.670, 0.050) m")
    assert "outside the workspace (x [0.15, 0.65]" in plan.outcome.message
    corner = skill.plan(push_plan(projection, (0.58, 0.42), (0.52, 0.38), (0.46, 0.34)), projection)
    assert corner.outcome.status is ExecutionStatus.PRECONDITION_FAILURE
    assert corner.outcome.message.startswith("the push's start lies at (0.580, 0.420) m")
    beyond_box = skill.plan(
        push_plan(projection, (0.54, 0.0), (0.58, 0.0), (0.62, 0.0)), projection
    )
    assert beyond_box.ok, beyond_box.outcome.message
    assert_chained_and_gated(beyond_box, kin, cfg)


def test_push_without_length_is_a_precondition_failure(
    kin: YumiKinematics, cfg: RobotConfig, projection: AffineProjection
) -> None:
    p = (0.35, 0.2)
    plan = DivergencePush(kin, cfg).plan(push_plan(projection, p, p, (0.36, 0.2)), projection)
    assert plan.ok  # a push from d itself is fine
    refused = DivergencePush(kin, cfg).plan(push_plan(projection, p, p, p), projection)
    assert refused.outcome.status is ExecutionStatus.PRECONDITION_FAILURE


def test_runner_polls_and_stops_at_a_failure(
    kin: YumiKinematics, cfg: RobotConfig, projection: AffineProjection
) -> None:
    fake = FakeBackend({a: kin.arm_joints(a) for a in ("left", "right")}, timed=True)
    gated = GatedBackend(fake, kin, cfg)
    plan = DivergencePush(kin, cfg).plan(
        push_plan(projection, (0.30, 0.25), (0.35, 0.28), (0.40, 0.31)), projection
    )
    runner = SequenceRunner(gated, plan)
    assert runner.tick() is None  # gripper closed, the approach started
    assert len(fake.motions) == 1 and fake.motion_status().running
    fake.step(plan.trajectories[0].duration_s + 0.01)
    fake.fail_next_motion("collision detected")
    assert runner.tick() is None  # the next motion has started, and will fail
    fake.step(plan.trajectories[1].duration_s)
    outcome = runner.tick()
    assert outcome is not None and outcome.status is ExecutionStatus.EXECUTION_FAILURE
    assert "collision detected" in outcome.message
    assert len(fake.motions) == 2
    assert runner.tick() == outcome and len(fake.motions) == 2


def test_runner_cancel_stops_the_motion(
    kin: YumiKinematics, cfg: RobotConfig, projection: AffineProjection
) -> None:
    fake = FakeBackend({a: kin.arm_joints(a) for a in ("left", "right")}, timed=True)
    plan = DivergencePush(kin, cfg).plan(
        push_plan(projection, (0.30, 0.25), (0.35, 0.28), (0.40, 0.31)), projection
    )
    runner = SequenceRunner(GatedBackend(fake, kin, cfg), plan)
    assert runner.tick() is None
    fake.step(0.1)
    runner.cancel()
    outcome = runner.tick()
    assert outcome is not None and outcome.status is ExecutionStatus.CANCELLED
    status = fake.motion_status()
    assert not status.running and status.outcome is not None
    assert status.outcome.status is ExecutionStatus.CANCELLED
    assert len(fake.motions) == 1


def test_a_ridge_following_push_keeps_to_the_planned_curve(
    kin: YumiKinematics, cfg: RobotConfig, projection: AffineProjection
) -> None:
    """A plan that follows a bent ridge is pushed along the bend, not along its chord."""
    # An arc on the table from (0.30, 0.20) through d = (0.35, 0.26) to (0.40, 0.20):
    # the chord start -> d -> end would cut 2 cm inside it.
    t = np.linspace(np.pi, 0.0, 121)
    arc = np.stack([0.35 + 0.05 * np.cos(t), 0.20 + 0.06 * np.sin(t)], axis=1)
    px = np.array([projection.table_to_pixel(x, y) for x, y in arc])
    base = push_plan(projection, tuple(arc[0]), tuple(arc[60]), tuple(arc[-1]))
    plan_px = dataclasses.replace(base, path=px, through_index=60, follows_ridge=True)
    skill = DivergencePush(kin, cfg)
    plan = skill.plan(plan_px, projection)
    assert_chained_and_gated(plan, kin, cfg)
    contact = [t for t in plan.trajectories if t.contact]
    pushed = np.vstack([kin.tcp_positions(plan.arm, t.positions_rad) for t in contact[1:-1]])
    # Every TCP sample of the push lies within a few millimetres of the planned curve.
    gap = np.min(np.linalg.norm(pushed[:, None, :2] - arc[None, :, :], axis=2), axis=1)
    assert gap.max() < 0.003, gap.max()
    assert np.linalg.norm(pushed[:, :2] - arc[60], axis=1).min() <= 1e-3
