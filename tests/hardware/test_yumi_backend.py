"""The yumi backend against a loopback controller (the RWS peer and EGM peers speaking the real
protocols): motions streamed in order, in range and in the controller's units; the gripper;
every fault ending the motion as BACKEND_FAULT with nothing sent afterwards; and the dry run
sending nothing at all."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.backends.backend import ExecutionStatus
from app.backends.gated_backend import GatedBackend
from app.hardware.controller_link import ControllerError
from app.robot.kinematics import YumiKinematics, chain_to_controller
from app.robot.robot_config import RobotConfig
from app.robot.trajectory import BimanualMotion, JointTrajectory, plan_joint_move
from tests.hardware.conftest import Frames, loopback_cell, yumi
from tests.hardware.fake_controller import FakeYumiController


def small_move(kin: YumiKinematics, cfg: RobotConfig, arm: str = "left") -> JointTrajectory:
    """A short joint move of ``arm`` away from where it is (about 0.3 s)."""
    goal = kin.arm_joints(arm) + np.array([0.05, -0.04, 0.03, 0.05, -0.05, 0.04, 0.06])
    plan = plan_joint_move(kin, arm, goal, cfg)
    assert plan.success, plan.reason
    return plan.trajectory


def run_to_end(backend: GatedBackend, traj: JointTrajectory):
    return backend.execute(traj, poll_s=0.005, timeout_s=5.0)


def egm_received(controller: FakeYumiController, arm: str) -> int:
    return len(controller.egm[arm].received)


def test_a_motion_streams_every_sample_in_degrees_with_joint_seven_as_external_axis(
    controller, kin, cfg, cell, frames
):
    backend = yumi(kin, cfg, cell, frames)
    try:
        traj = small_move(kin, cfg)
        outcome = run_to_end(backend, traj)
        assert outcome.ok, outcome.message
        got = np.vstack(controller.egm["left"].received)
        want = np.degrees(chain_to_controller(traj.positions_rad))
        # the start is held through RAPID's ramp-in (hold_start_s of wall time: on a loaded
        # machine the peer sends fewer packets in it), then the peer's packets are the clock
        hold = round(cell.egm.hold_start_s / cfg.control_period_s)
        at_start = np.all(np.isclose(got, want[0], atol=1e-6), axis=1)
        held = int(np.argmin(at_start)) if not at_start.all() else len(got)
        assert hold > 0 and held >= 1, (held, hold)
        # in order: each target is the sample its packet's sequence number reached (or, after
        # a packet missed on this loaded machine, a speed-limited step towards it)
        dist = np.linalg.norm(got[held:, None, :] - want[None, :, :], axis=2)
        nearest = np.argmin(dist, axis=1)
        assert np.all(np.diff(nearest) >= 0)
        on_path = dist[np.arange(len(nearest)), nearest] < 1e-6
        assert on_path.mean() > 0.8
        assert np.allclose(got[-1], want[-1], atol=1e-6)
        # in range: within the URDF's limits (controller order, degrees)
        lo, hi = (np.degrees(chain_to_controller(v)) for v in kin.joint_limits("left"))
        assert np.all(got >= lo - 1e-6) and np.all(got <= hi + 1e-6)
        # never more than one cycle's travel at the speed limit
        vmax = [lim.max_velocity_rad_s for lim in cfg.joint_limits.by_controller_joint()]
        step = np.degrees(np.array(vmax) * cfg.control_period_s)
        diffs = np.abs(np.diff(np.vstack([want[0], got]), axis=0))
        assert np.all(diffs <= step + 1e-9)
        # RAPID was told to run and then to stop, and the arm's measured joints moved
        sets = controller.variable_posts()
        assert sets.index(("T_ROB_L/TRACE_EGM/trace_command", "1")) < sets.index(
            ("T_ROB_L/TRACE_EGM/trace_stop", "1")
        )
        assert np.allclose(backend.joint_state()["left"], traj.goal, atol=1e-6)
        assert egm_received(controller, "right") == 0
    finally:
        backend.close()


def test_joint_state_reads_the_controllers_degrees_into_chain_radians(
    controller, kin, cfg, cell, frames
):
    deg = np.array([10.0, -20.0, 30.0, -40.0, 50.0, 60.0, -70.0])  # controller order 1..7
    controller.rws.set_joints("ROB_R", deg)
    backend = yumi(kin, cfg, cell, frames)
    try:
        q = backend.joint_state()["right"]
        # chain order is 1, 2, 7, 3, 4, 5, 6
        assert np.allclose(np.degrees(q), [10.0, -20.0, -70.0, 30.0, -40.0, 50.0, 60.0])
    finally:
        backend.close()


def test_the_gripper_goes_through_rapid_in_millimetres(controller, kin, cfg, cell, frames):
    backend = yumi(kin, cfg, cell, frames)
    try:
        outcome = backend.set_gripper("right", 0.012)
        assert outcome.ok, outcome.message
        assert controller.gripper_moves == [("right", 12.0)]
        assert backend.gripper_state()["right"] == pytest.approx(0.012)
        # the gate still refuses an opening outside the fingers' travel, before RAPID sees it
        posts = len(controller.rws.posts())
        refused = backend.set_gripper("right", 0.2)
        assert refused.status is ExecutionStatus.PRECONDITION_FAILURE
        assert len(controller.rws.posts()) == posts
    finally:
        backend.close()


def assert_stopped_for_good(backend, controller, kin, cfg) -> None:
    """After a fault nothing more is sent: no RWS write, no EGM target, for motions or the
    gripper, until a new backend is made."""
    posts = len(controller.rws.posts())
    received = {arm: egm_received(controller, arm) for arm in ("left", "right")}
    again = backend.start_motion(small_move(kin, cfg, "right"))
    assert again.status is ExecutionStatus.BACKEND_FAULT
    assert "restart" in again.message
    assert backend.set_gripper("left", 0.01).status is ExecutionStatus.BACKEND_FAULT
    time.sleep(0.05)
    assert len(controller.rws.posts()) == posts
    assert {arm: egm_received(controller, arm) for arm in ("left", "right")} == received


@pytest.mark.parametrize(
    ("fault", "words"),
    [
        ("silent_after", "stopped answering"),
        ("motors_off_after", "motors went off"),
        ("rapid_stops_after", "RAPID task stopped"),
    ],
)
def test_a_fault_while_streaming_ends_the_motion_and_stops_the_backend(
    controller, kin, cfg, cell, frames, fault, words
):
    setattr(controller.egm["left"], fault, 20)
    backend = yumi(kin, cfg, cell, frames)
    try:
        outcome = run_to_end(backend, small_move(kin, cfg))
        assert outcome.status is ExecutionStatus.BACKEND_FAULT
        assert words in outcome.message
        # no target after the fault's packet
        assert egm_received(controller, "left") <= 21
        assert_stopped_for_good(backend, controller, kin, cfg)
    finally:
        backend.close()


def test_lost_packets_beyond_the_limit_are_a_fault(controller, kin, cfg, ports, frames):
    cell = loopback_cell(ports, max_missed_packets=10)
    controller.egm["left"].lose = set(range(1060, 1075))  # 60 ms: under the timeout
    backend = yumi(kin, cfg, cell, frames)
    try:
        outcome = run_to_end(backend, small_move(kin, cfg))
        assert outcome.status is ExecutionStatus.BACKEND_FAULT
        assert "lost" in outcome.message
        assert_stopped_for_good(backend, controller, kin, cfg)
    finally:
        backend.close()


def test_a_controller_whose_web_services_stop_answering_is_a_fault(
    controller, kin, cfg, cell, frames
):
    backend = yumi(kin, cfg, cell, frames)
    try:
        controller.rws.answering = False
        t0 = time.monotonic()
        outcome = run_to_end(backend, small_move(kin, cfg))
        assert time.monotonic() - t0 < 3.0
        assert outcome.status is ExecutionStatus.BACKEND_FAULT
        assert "did not answer" in outcome.message
        assert egm_received(controller, "left") == 0
        controller.rws.answering = True
        assert_stopped_for_good(backend, controller, kin, cfg)
    finally:
        controller.rws.answering = True
        backend.close()


def test_a_camera_with_no_frame_stops_the_backend(controller, kin, cfg, cell, frames):
    backend = yumi(kin, cfg, cell, frames)
    try:
        frames.fail = True
        with pytest.raises(ControllerError.__mro__[1], match="no frame"):
            backend.capture_image()
        assert_stopped_for_good(backend, controller, kin, cfg)
    finally:
        backend.close()


@pytest.mark.parametrize(
    ("ctrlstate", "execution", "words"),
    [
        ("motoroff", "running", "motors are off"),
        ("emergencystop", "running", "emergency stop"),
        ("guardstop", "running", "guard stop"),
        ("motoron", "stopped", "RAPID is not running"),
    ],
)
def test_a_controller_that_is_not_ready_is_refused_at_connection(
    controller, kin, cfg, cell, frames, ctrlstate, execution, words
):
    controller.rws.ctrlstate = ctrlstate
    controller.rws.execution = execution
    with pytest.raises(ControllerError, match=words):
        yumi(kin, cfg, cell, frames)
    assert controller.rws.posts() == []


def test_wrong_credentials_say_which_user(controller, kin, cfg, cell, frames, monkeypatch):
    monkeypatch.setenv("TRACE_RWS_PASSWORD", "not-the-password")
    with pytest.raises(ControllerError, match="Default User"):
        yumi(kin, cfg, cell, frames)


def test_the_dry_run_plans_and_checks_but_sends_nothing(controller, kin, cfg, cell, frames):
    backend = yumi(kin, cfg, cell, frames, dry_run=True)
    try:
        traj = small_move(kin, cfg)
        assert run_to_end(backend, traj).ok
        assert backend.set_gripper("left", 0.01).ok
        # the arm moved in the backend's model, so the next plan starts from there
        assert np.allclose(backend.joint_state()["left"], traj.goal)
        # the gate still refuses what it refuses: a move that starts elsewhere
        stale = plan_joint_move(kin, "left", kin.nominal("left"), cfg, start=traj.start)
        assert backend.start_motion(stale.trajectory).status is ExecutionStatus.SAFETY_REFUSED
        assert len(backend.inner.dry_run_log) == 2
        assert controller.rws.posts() == []
        assert all(peer.sessions == 0 for peer in controller.egm.values())
        assert backend.inner.streams == {}
    finally:
        backend.close()


def test_the_dry_run_connects_even_when_the_motors_are_off(controller, kin, cfg, cell, frames):
    controller.rws.ctrlstate = "motoroff"
    backend = yumi(kin, cfg, cell, frames, dry_run=True)
    try:
        assert run_to_end(backend, small_move(kin, cfg)).ok
        assert controller.rws.posts() == []
    finally:
        backend.close()


def test_frames_come_from_the_camera(controller, kin, cfg, cell):
    image = np.random.default_rng(0).integers(0, 255, (40, 60, 3), dtype=np.uint8)
    backend = yumi(kin, cfg, cell, Frames(image))
    try:
        assert np.array_equal(backend.capture_image(), image)
    finally:
        backend.close()
    assert isinstance(backend.inner.camera, Frames) and backend.inner.camera.closed


def test_a_rapid_error_code_is_reported_with_its_meaning(controller, kin, cfg, cell, frames):
    backend = yumi(kin, cfg, cell, frames)
    try:
        controller.gripper_error = 23
        outcome = backend.set_gripper("left", 0.01)
        assert outcome.status is ExecutionStatus.BACKEND_FAULT
        assert "error 23" in outcome.message and "2 mm" in outcome.message
    finally:
        backend.close()


def test_motors_switched_off_between_motions_stop_the_next_one_before_rapid_is_told(
    controller, kin, cfg, cell, frames
):
    backend = yumi(kin, cfg, cell, frames)
    try:
        assert run_to_end(backend, small_move(kin, cfg)).ok
        controller.rws.ctrlstate = "motoroff"
        posts = len(controller.rws.posts())
        outcome = run_to_end(backend, small_move(kin, cfg, "right"))
        assert outcome.status is ExecutionStatus.BACKEND_FAULT
        assert "motors are off" in outcome.message
        assert len(controller.rws.posts()) == posts
        assert controller.egm["right"].sessions == 0
    finally:
        backend.close()


def test_web_services_lost_during_a_stream_end_the_motion_as_a_fault(
    controller, kin, cfg, cell, frames
):
    rws = controller.rws

    def go_silent(count: int) -> None:
        if count == 30:
            rws.answering = False

    controller.egm["left"].on_packet = go_silent
    backend = yumi(kin, cfg, cell, frames)
    try:
        outcome = run_to_end(backend, small_move(kin, cfg))
        assert outcome.status is ExecutionStatus.BACKEND_FAULT
        assert "did not answer" in outcome.message
        rws.answering = True
        time.sleep(0.1)  # the held request (sent before the fault) completes now
        assert_stopped_for_good(backend, controller, kin, cfg)
    finally:
        rws.answering = True
        backend.close()


def test_a_controller_without_the_rapid_module_says_to_load_it(controller, kin, cfg, cell, frames):
    with controller.rws.lock:
        for key in [k for k in controller.rws.rapid if k.startswith("T_ROB_L/")]:
            del controller.rws.rapid[key]
    with pytest.raises(ControllerError, match="TRACE_EGM loaded"):
        yumi(kin, cfg, cell, frames, dry_run=True)


@pytest.mark.parametrize("after_stop", ["stopped", "running"])
def test_packets_that_go_on_after_the_stop_do_not_fail_the_motion(
    controller, kin, cfg, ports, frames, after_stop
):
    controller.after_stop = after_stop
    cell = loopback_cell(ports, end_timeout_s=3.0)
    backend = yumi(kin, cfg, cell, frames)
    try:
        t0 = time.monotonic()
        outcome = run_to_end(backend, small_move(kin, cfg))
        assert outcome.ok, outcome.message
        # packets saying EGM stopped end the wait at once, and so does RAPID's ack (asked
        # while the packets are still answered), long before the 3 s end timeout
        assert time.monotonic() - t0 < 2.0
    finally:
        backend.close()


def _run_pair(backend: GatedBackend, left: JointTrajectory, right: JointTrajectory):
    started = backend.start_bimanual(BimanualMotion(left, right))
    if not started.ok:
        return started
    t_end = time.monotonic() + 5.0
    while backend.motion_status().running and time.monotonic() < t_end:
        time.sleep(0.005)
    status = backend.motion_status()
    assert not status.running, "the bimanual motion did not end"
    return status.outcome


def test_a_bimanual_motion_streams_both_arms_at_once(controller, kin, cfg, cell, frames):
    backend = yumi(kin, cfg, cell, frames)
    assert backend.supports_bimanual
    try:
        left, right = small_move(kin, cfg, "left"), small_move(kin, cfg, "right")
        outcome = _run_pair(backend, left, right)
        assert outcome.ok, outcome.message
        for arm, traj in (("left", left), ("right", right)):
            got = np.vstack(controller.egm[arm].received)
            assert np.allclose(got[-1], np.degrees(chain_to_controller(traj.goal)), atol=1e-6)
            assert np.allclose(backend.joint_state()[arm], traj.goal, atol=1e-6)
        # both sessions were open together: each task was told to run before either stopped
        sets = controller.variable_posts()
        tasks = ("T_ROB_L", "T_ROB_R")
        runs = [sets.index((f"{task}/TRACE_EGM/trace_command", "1")) for task in tasks]
        stops = [sets.index((f"{task}/TRACE_EGM/trace_stop", "1")) for task in tasks]
        assert max(runs) < min(stops)
        # and a motion after it, planned from the measured joints, runs too
        backend.sync_kinematics()
        assert run_to_end(backend, small_move(kin, cfg, "left")).ok
    finally:
        backend.close()


def test_a_fault_on_one_arm_of_a_bimanual_motion_stops_both(controller, kin, cfg, cell, frames):
    controller.egm["right"].silent_after = 20
    backend = yumi(kin, cfg, cell, frames)
    try:
        outcome = _run_pair(backend, small_move(kin, cfg, "left"), small_move(kin, cfg, "right"))
        assert outcome.status is ExecutionStatus.BACKEND_FAULT
        time.sleep(0.05)  # the left arm's last answer, sent before it stopped, may be in flight
        assert "stopped answering" in outcome.message and "right arm" in outcome.message
        assert egm_received(controller, "right") <= 21
        assert_stopped_for_good(backend, controller, kin, cfg)
    finally:
        backend.close()


def test_the_dry_run_logs_a_bimanual_motion_and_sends_nothing(controller, kin, cfg, cell, frames):
    backend = yumi(kin, cfg, cell, frames, dry_run=True)
    try:
        left, right = small_move(kin, cfg, "left"), small_move(kin, cfg, "right")
        assert _run_pair(backend, left, right).ok
        log_lines = backend.inner.dry_run_log
        assert len(log_lines) == 2 and all("at the same time" in line for line in log_lines)
        for arm, traj in (("left", left), ("right", right)):
            assert np.allclose(backend.joint_state()[arm], traj.goal)
        assert controller.rws.posts() == []
    finally:
        backend.close()
