"""A loopback EGM peer: one arm of an IRC5 controller in an EGM joint session, for tests.

:class:`EgmPeer` does what the controller does once RAPID has run EGMRunJoint: every cycle it
sends an ``EgmRobot`` protobuf message (header with sequence number and time, measured and
planned joints 1-6 and joint 7 as the first external axis, motor state, RAPID execution
state) over UDP to the PC's port, and reads the PC's ``EgmSensor`` answers, recording every
joint target in order. Its arm goes to the last target it received (a perfect servo), unless
told to stand still.

Faults to inject: :attr:`EgmPeer.lose` (sequence numbers whose packets are never sent: lost on
the network), :attr:`EgmPeer.silent_after` (the controller stops answering after that many
packets), :attr:`EgmPeer.motors_off_after`, :attr:`EgmPeer.rapid_stops_after`, and
:attr:`EgmPeer.frozen` (the arm does not move: blocked).

The messages are built with the protobuf classes of ``abb_robot_client`` (ABB's egm.proto).
"""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import Callable

import numpy as np
from abb_robot_client._egm_protobuf import egm_pb2

log = logging.getLogger(__name__)


class EgmPeer:
    """The controller's EGM side for one arm, sending to ``127.0.0.1:pc_port``."""

    def __init__(self, pc_port: int, joints_deg: np.ndarray, period_s: float = 0.004) -> None:
        self.pc_address = ("127.0.0.1", int(pc_port))
        self.period_s = period_s
        self.joints_deg = np.asarray(joints_deg, dtype=float).copy()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.received: list[np.ndarray] = []
        #: each target's speed reference, degrees per second (joints 1-6, then joint 7)
        self.speeds: list[np.ndarray] = []
        #: how many answers each cycle brought (a PC that catches up in a burst sends many)
        self.answers_per_cycle: list[int] = []
        self.sensor_seqnos: list[int] = []
        #: for each answer, the newest sequence number the peer had sent when it read it: the
        #: answer was to that packet or an earlier one
        self.read_after_seqnos: list[int] = []
        self.sessions = 0
        self.packets_sent = 0
        self.lose: set[int] = set()
        self.silent_after: int | None = None
        self.motors_off_after: int | None = None
        self.rapid_stops_after: int | None = None
        self.frozen = False
        #: the packets say EGM has stopped (after EGMStop, before the session is torn down)
        self.egm_stopped = False
        self.on_packet: Callable[[int], None] | None = None
        self._seqno = 1000
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def last_seqno(self) -> int:
        """The newest sequence number sent (before the first packet: the one before it)."""
        return self._seqno

    @property
    def in_session(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start_session(self) -> None:
        """Begin sending packets every cycle (RAPID entered EGMRunJoint)."""
        if self.in_session:
            return
        self.sessions += 1
        self.egm_stopped = False
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def end_session(self) -> None:
        """Stop sending (RAPID's EGMStop ended the session)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    def close(self) -> None:
        self.end_session()
        self.sock.close()

    def _message(self, seqno: int, count: int) -> bytes:
        msg = egm_pb2.EgmRobot()
        msg.header.seqno = seqno
        msg.header.tm = int(time.monotonic() * 1000) % 2**32
        msg.header.mtype = egm_pb2.EgmHeader.MSGTYPE_DATA
        with self._lock:
            joints = self.joints_deg.copy()
        for part in (msg.feedBack, msg.planned):
            part.joints.joints.extend(joints[:6].tolist())
            part.externalJoints.joints.extend(joints[6:7].tolist())
        motors_off = self.motors_off_after is not None and count >= self.motors_off_after
        msg.motorState.state = (
            egm_pb2.EgmMotorState.MOTORS_OFF if motors_off else egm_pb2.EgmMotorState.MOTORS_ON
        )
        msg.mciState.state = (
            egm_pb2.EgmMCIState.MCI_STOPPED if self.egm_stopped else egm_pb2.EgmMCIState.MCI_RUNNING
        )
        stopped = self.rapid_stops_after is not None and count >= self.rapid_stops_after
        msg.rapidExecState.state = (
            egm_pb2.EgmRapidCtrlExecState.RAPID_STOPPED
            if stopped
            else egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING
        )
        return msg.SerializeToString()

    def _read_answers(self) -> None:
        got = 0
        while True:
            try:
                data, _ = self.sock.recvfrom(65536)
            except (BlockingIOError, OSError):
                self.answers_per_cycle.append(got)
                return
            sensor = egm_pb2.EgmSensor()
            sensor.ParseFromString(data)
            robot = list(sensor.planned.joints.joints)
            ext = list(sensor.planned.externalJoints.joints)
            if len(robot) != 6 or len(ext) != 1:
                log.error(
                    "EGM peer: a target with %d robot and %d external joints", len(robot), len(ext)
                )
                continue
            target = np.array([*robot, *ext])
            got += 1
            self.received.append(target)
            speed = [*sensor.speedRef.joints.joints, *sensor.speedRef.externalJoints.joints]
            self.speeds.append(np.array(speed) if len(speed) == 7 else np.full(7, np.nan))
            self.sensor_seqnos.append(int(sensor.header.seqno))
            self.read_after_seqnos.append(self._seqno)
            if not self.frozen:
                with self._lock:
                    self.joints_deg = target.copy()

    def _run(self) -> None:
        count = 0
        next_t = time.monotonic()
        while not self._stop.is_set():
            self._read_answers()
            silent = self.silent_after is not None and count >= self.silent_after
            if not silent:
                self._seqno += 1
                if self._seqno not in self.lose:
                    self.sock.sendto(self._message(self._seqno, count), self.pc_address)
                    self.packets_sent += 1
                count += 1
                if self.on_packet is not None:
                    self.on_packet(count)
            # A controller keeps its cycle; a test thread held up by the others does not send
            # the cycles it missed in a burst (that would look like lost packets), it goes on.
            next_t = max(next_t + self.period_s, time.monotonic())
            self._stop.wait(max(0.0, next_t - time.monotonic()))
        self._read_answers()
