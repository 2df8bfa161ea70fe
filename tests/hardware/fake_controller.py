"""A whole simulated YuMi controller on loopback: the RWS peer, one EGM peer per arm, and the
behaviour of ``robot_config/rapid/TRACE_EGM.mod`` that ties them together.

:class:`FakeYumiController` answers RWS as the controller does (:mod:`tests.hardware.rws_peer`)
and plays RAPID's part of the protocol when the PC sets the module's variables: command 1
starts the arm's EGM session (:mod:`tests.hardware.egm_peer`) from the arm's measured joints;
``trace_stop`` ends it, leaves the arm where EGM brought it (its RWS joint target follows) and
counts ``trace_ack`` up; command 2 moves the gripper to ``trace_grip_mm`` and counts the ack.
"""

from __future__ import annotations

import itertools
import socket
import threading

import numpy as np

from app.hardware.controller_units import to_controller_deg
from tests.hardware.egm_peer import EgmPeer
from tests.hardware.rws_peer import RwsPeer

MODULE = "TRACE_EGM"
VARIABLES = ("trace_command", "trace_grip_mm", "trace_stop", "trace_ack", "trace_error")
TASKS = {"left": "T_ROB_L", "right": "T_ROB_R"}
MECHUNITS = {"left": "ROB_L", "right": "ROB_R"}


#: The PC's EGM ports are handed out from below Linux's ephemeral range (32768 up): a port
#: the OS picks for a socket bound to port 0 (the peers' own) is never one of them, so none
#: is taken between being found free and the backend binding it.
_PORT_RANGE = range(20000, 32000)
_ports = itertools.cycle(_PORT_RANGE)


def free_udp_port() -> int:
    """A UDP port free on loopback now and outside the ephemeral range (the backend binds it a
    moment later); each call gives another one."""
    for port in itertools.islice(_ports, len(_PORT_RANGE)):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
    raise RuntimeError(f"no free UDP port in {_PORT_RANGE.start}-{_PORT_RANGE.stop - 1}")


class FakeYumiController:
    """The controller, with both arms at ``joints`` (chain order, radians), motors on, RAPID
    running; the PC's EGM ports are ``egm_ports`` (arm -> port)."""

    def __init__(self, joints: dict[str, np.ndarray], egm_ports: dict[str, int]) -> None:
        self.rws = RwsPeer().start()
        self.rws.ctrlstate = "motoron"
        self.rws.execution = "running"
        self.egm: dict[str, EgmPeer] = {}
        self.arm_of_task = {task: arm for arm, task in TASKS.items()}
        self.gripper_moves: list[tuple[str, float]] = []
        #: a trace_error code RAPID reports for the next gripper command (0: none)
        self.gripper_error = 0
        #: what the arm's EGM packets do after trace_stop: stop at once ("quiet"), go on for
        #: a while saying EGM has stopped ("stopped"), or go on unchanged ("running")
        self.after_stop = "quiet"
        self._lock = threading.Lock()
        for arm in TASKS:
            deg = to_controller_deg(joints[arm])
            self.rws.set_joints(MECHUNITS[arm], deg)
            for var in VARIABLES:
                self.rws.set_rapid(self.key(arm, var), "0")
            self.egm[arm] = EgmPeer(egm_ports[arm], deg)
        self.rws.on_set_variable(self._on_set)

    @staticmethod
    def key(arm: str, var: str) -> str:
        return f"{TASKS[arm]}/{MODULE}/{var}"

    def value(self, arm: str, var: str) -> float:
        with self.rws.lock:
            return float(self.rws.rapid[self.key(arm, var)])

    def _ack(self, arm: str) -> None:
        with self.rws.lock:
            self.rws.rapid[self.key(arm, "trace_command")] = "0"
            self.rws.rapid[self.key(arm, "trace_stop")] = "0"
            ack = float(self.rws.rapid[self.key(arm, "trace_ack")])
            self.rws.rapid[self.key(arm, "trace_ack")] = f"{ack + 1:g}"

    def _on_set(self, task: str, var: str, value: str) -> None:
        arm = self.arm_of_task.get(task)
        name = var.rpartition("/")[2]
        if arm is None:
            return
        peer = self.egm[arm]
        if name == "trace_command" and float(value) == 1:
            with self.rws.lock:
                peer.joints_deg = np.array(self.rws.jointtargets[MECHUNITS[arm]], dtype=float)
            peer.start_session()
        elif name == "trace_command" and float(value) == 2:
            self.gripper_moves.append((arm, self.value(arm, "trace_grip_mm")))
            self.rws.set_rapid(self.key(arm, "trace_error"), f"{self.gripper_error:g}")
            self._ack(arm)
        elif name == "trace_stop" and float(value) == 1:
            self.rws.set_joints(MECHUNITS[arm], peer.joints_deg)
            if self.after_stop == "quiet":
                peer.end_session()
            else:
                peer.egm_stopped = self.after_stop == "stopped"
                threading.Timer(1.5, peer.end_session).start()
            self._ack(arm)

    def variable_posts(self) -> list[tuple[str, str]]:
        """The RAPID variables the PC set, in order: ("T_ROB_L/TRACE_EGM/x", value)."""
        prefix = "/rw/rapid/symbol/data/RAPID/"
        return [
            (r.path[len(prefix) :], r.form.get("value", ""))
            for r in self.rws.posts()
            if r.path.startswith(prefix)
        ]

    def close(self) -> None:
        for peer in self.egm.values():
            peer.close()
        self.rws.close()
