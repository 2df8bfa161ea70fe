"""One arm's EGM stream against a loopback controller peer that speaks EGM's protobuf messages:
targets in order, never a jump, and each fault ends the stream with nothing sent after it."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from app.backends.backend import ExecutionStatus
from app.hardware.egm_stream import EgmArmStream
from app.hardware.real_cell_config import EgmSettings
from tests.hardware.egm_peer import EgmPeer

START = np.array([30.0, -60.0, 45.0, -100.0, 60.0, 55.0, -50.0])
MAX_STEP = np.full(7, 0.25)  # degrees per cycle


def settings(**overrides: float) -> EgmSettings:
    values = dict(
        start_timeout_s=1.0,
        feedback_timeout_s=0.1,
        max_missed_packets=5,
        start_tolerance_rad=0.01,
        hold_start_s=0.0,
        max_tracking_error_rad=0.05,
        settle_tolerance_rad=0.001,
        settle_timeout_s=0.5,
        end_timeout_s=1.0,
    )
    values.update(overrides)
    return EgmSettings(**values)  # type: ignore[arg-type]


def ramp(n: int = 100, travel_deg: float = 10.0) -> np.ndarray:
    """A smooth move of every joint by ``travel_deg`` over ``n`` cycles, controller order."""
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n))
    return START + s[:, None] * travel_deg


@pytest.fixture
def stream():
    s = EgmArmStream("left", 0, settings(), MAX_STEP, 0.004)
    yield s
    s.close()


@pytest.fixture
def peer(stream: EgmArmStream):
    p = EgmPeer(stream.port, START)
    yield p
    p.close()


def run(stream: EgmArmStream, peer: EgmPeer, targets: np.ndarray, cancel=None):
    peer.start_session()
    report = stream.follow(targets, cancel or threading.Event())
    time.sleep(0.03)  # let the peer read the last answers
    return report


def steps_ok(received: list[np.ndarray], first: np.ndarray) -> float:
    """The largest change between consecutive targets (from the measured start), degrees."""
    seq = np.vstack([first, *received])
    return float(np.max(np.abs(np.diff(seq, axis=0))))


def test_the_stream_sends_the_trajectory_in_order_and_settles_at_its_goal(stream, peer):
    targets = ramp()
    report = run(stream, peer, targets)
    assert report.outcome.ok, report.outcome.message
    got = np.vstack(peer.received)
    assert np.allclose(got[-1], targets[-1])
    # in order: each joint moves monotonically, as the ramp does
    assert np.all(np.diff(got, axis=0) >= -1e-9)
    # the targets are the trajectory's samples, one per packet (after a packet this loaded
    # machine missed, a speed-limited step towards the next sample)
    dist = np.linalg.norm(got[:, None, :] - targets[None, :, :], axis=2)
    assert (dist.min(axis=1) < 1e-9).mean() > 0.8
    assert steps_ok(peer.received, START) <= MAX_STEP[0] + 1e-9
    # the sensor's header numbers its messages
    assert peer.sensor_seqnos == sorted(peer.sensor_seqnos)


def test_joint_seven_travels_as_the_external_axis(stream, peer):
    targets = ramp()
    targets[:, 6] = START[6] + np.linspace(0.0, 5.0, len(targets))
    targets[:, :6] = START[:6]
    report = run(stream, peer, targets)
    assert report.outcome.ok
    got = np.vstack(peer.received)
    assert np.allclose(got[:, :6], START[:6])
    assert got[-1, 6] == pytest.approx(START[6] + 5.0)


def test_a_jump_in_the_trajectory_is_spread_over_cycles_at_the_speed_limit(stream, peer):
    targets = np.vstack([START, START + 4.0, START + 4.0])
    report = run(stream, peer, targets)
    assert report.outcome.ok
    assert steps_ok(peer.received, START) <= MAX_STEP[0] + 1e-9
    assert np.allclose(peer.received[-1], START + 4.0)
    assert len(peer.received) >= 4.0 / MAX_STEP[0]


def test_a_few_lost_packets_are_tolerated_without_a_jump(stream, peer):
    peer.lose = {1010, 1011, 1012, 1030}
    report = run(stream, peer, ramp())
    assert report.outcome.ok, report.outcome.message
    assert steps_ok(peer.received, START) <= MAX_STEP[0] + 1e-9


def test_too_many_lost_packets_in_a_row_are_a_fault_and_nothing_follows(stream, peer):
    peer.lose = set(range(1020, 1030))
    report = run(stream, peer, ramp())
    assert report.outcome.status is ExecutionStatus.BACKEND_FAULT
    assert "lost" in report.outcome.message
    sent = len(peer.received)
    time.sleep(0.05)
    assert len(peer.received) == sent == report.targets_sent


def test_a_controller_that_stops_answering_is_a_fault(stream, peer):
    peer.silent_after = 20
    t0 = time.monotonic()
    report = run(stream, peer, ramp())
    assert report.outcome.status is ExecutionStatus.BACKEND_FAULT
    assert "stopped answering" in report.outcome.message
    assert time.monotonic() - t0 < 1.0
    assert report.targets_sent <= 21


@pytest.mark.parametrize(
    ("fault", "words"),
    [("motors_off_after", "motors went off"), ("rapid_stops_after", "RAPID task stopped")],
)
def test_motors_off_or_a_stopped_task_is_a_fault(stream, peer, fault, words):
    setattr(peer, fault, 15)
    report = run(stream, peer, ramp())
    assert report.outcome.status is ExecutionStatus.BACKEND_FAULT
    assert words in report.outcome.message
    assert report.targets_sent <= 16


def test_an_arm_that_does_not_follow_fails_the_motion(stream, peer):
    peer.frozen = True
    report = run(stream, peer, ramp(200, 40.0))
    assert report.outcome.status is ExecutionStatus.EXECUTION_FAILURE
    assert "does not follow" in report.outcome.message


def test_an_arm_away_from_the_start_is_refused_before_any_target(stream, peer):
    report = run(stream, peer, ramp() + 3.0)
    assert report.outcome.status is ExecutionStatus.PRECONDITION_FAILURE
    assert peer.received == []


def test_no_session_is_a_fault_within_the_start_timeout():
    s = EgmArmStream("right", 0, settings(start_timeout_s=0.2), MAX_STEP, 0.004)
    try:
        t0 = time.monotonic()
        report = s.follow(ramp(), threading.Event())
        assert time.monotonic() - t0 < 0.5
        assert report.outcome.status is ExecutionStatus.BACKEND_FAULT
        assert f"UDP port {s.port}" in report.outcome.message
    finally:
        s.close()


def test_cancel_holds_the_last_target(stream, peer):
    cancel = threading.Event()
    peer.on_packet = lambda count: cancel.set() if count == 30 else None
    report = run(stream, peer, ramp(300), cancel)
    assert report.outcome.status is ExecutionStatus.CANCELLED
    assert np.allclose(peer.received[-1], peer.received[-2])
    assert len(peer.received) < 60


def test_a_pc_that_falls_behind_answers_once_and_the_arm_never_jumps(stream, peer, monkeypatch):
    real_send = stream._send
    calls = {"n": 0}

    def slow_send(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 20:
            time.sleep(0.015)  # about 4 controller cycles (5 may be missed)
        real_send(*args, **kwargs)

    monkeypatch.setattr(stream, "_send", slow_send)
    report = run(stream, peer, ramp())
    assert report.outcome.ok, report.outcome.message
    # after the stall the PC answered the newest packet, not each one it missed: no burst of
    # targets reached the controller in one cycle (a UDP answer may straddle a cycle: two)
    assert max(peer.answers_per_cycle) <= 2
    assert steps_ok(peer.received, START) <= MAX_STEP[0] + 1e-9


def test_each_target_carries_its_speed(stream, peer):
    report = run(stream, peer, ramp())
    assert report.outcome.ok
    targets = np.vstack([START, *peer.received])
    speeds = np.vstack(peer.speeds)
    assert np.allclose(speeds, np.diff(targets, axis=0) / 0.004, atol=1e-6)
    assert np.max(np.abs(speeds)) > 10.0  # it moved


def test_the_start_is_held_through_the_ramp_in():
    """0.1 s of hold is 25 controller cycles, counted by the controller's sequence numbers:
    every answer to one of the first 25 packets after the stream's first is the start, however
    many of them this machine, loaded, left unanswered."""
    s = EgmArmStream("left", 0, settings(hold_start_s=0.1), MAX_STEP, 0.004)
    p = EgmPeer(s.port, START)
    first = p.last_seqno + 1  # the session's first packet; the stream's first is it or later
    try:
        report = run(s, p, ramp())
        assert report.outcome.ok
        got = np.vstack(p.received)
        held = np.array(p.read_after_seqnos) <= first + 25
        assert held.sum() >= 5  # the peer read answers within the hold
        assert np.allclose(got[held], START)
        assert not np.allclose(got[30], START)
    finally:
        p.close()
        s.close()
