"""The real ABB YuMi and its overhead camera behind the :class:`RobotBackend` interface.

:class:`YumiBackend` drives both arms of an IRC5 controller (RobotWare 6) running
``robot_config/rapid/TRACE_EGM.mod`` in its tasks T_ROB_L and T_ROB_R:

- state through Robot Web Services (:mod:`app.hardware.controller_link`): controller state,
  operation mode, RAPID execution, each arm's measured joints;
- a motion: RWS sets the arm's ``trace_command`` to 1, RAPID opens an EGM joint session, and a
  thread streams the trajectory's samples as joint targets at the controller's rate
  (:mod:`app.hardware.egm_stream`); at the end RWS sets ``trace_stop`` and the backend waits
  until RAPID has closed the session (its ``trace_ack`` counts up). A bimanual motion runs one
  such thread per arm at once, each task with its own session and EGM port; when one arm fails
  the other stops where it is, and the motion ends when both threads have;
- the gripper: ``trace_grip_mm`` and ``trace_command`` 2 (SmartGripper ``g_MoveTo``), waited
  for through ``trace_ack``;
- images from the UVC camera (:mod:`app.hardware.uvc_camera`), or any frame source given.

Faults (the controller does not answer, lost EGM packets, an emergency stop or motors off, a
RAPID task that stops, a camera with no frame) end the running motion as BACKEND_FAULT, and
the backend is then stopped for good: every later motion or gripper command is answered
BACKEND_FAULT without anything being sent, until the user restarts the application.

With ``dry_run`` the backend connects and reads the controller's state and joints, and then
sends nothing: motions (already through the safety gate, as every motion is) and gripper
commands are logged and recorded in :attr:`YumiBackend.dry_run_log`, and the arms move only
in the backend's own model of them, so that whole skills can be planned and checked.

The clock is the wall clock: :meth:`step` waits.
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np

from app.backends.backend import (
    BackendError,
    ExecutionStatus,
    FrameSource,
    MotionOutcome,
    MotionStatus,
    RobotBackend,
    start_refusal,
)
from app.backends.factory import register_backend
from app.hardware.controller_link import ControllerError, ControllerLink
from app.hardware.controller_units import from_controller, to_controller_deg
from app.hardware.egm_stream import EgmArmStream
from app.hardware.real_cell_config import RealCellConfig, rws_connection
from app.robot.kinematics import ARMS, FINGER_RANGE_M, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.trajectory import BimanualMotion, JointTrajectory

log = logging.getLogger(__name__)

#: the RAPID module's variables (robot_config/rapid/TRACE_EGM.mod)
COMMAND, GRIP_MM, STOP, ACK, ERROR = (
    "trace_command",
    "trace_grip_mm",
    "trace_stop",
    "trace_ack",
    "trace_error",
)
IDLE, RUN_EGM, MOVE_GRIPPER = 0, 1, 2

#: what TRACE_EGM.mod's trace_error codes mean
RAPID_ERRORS = {
    1: "RAPID got an unknown command",
    10: "the EGM session timed out on the controller (ERR_UDPUC_COMM: no answers from this PC)",
    11: "EGM failed on the controller",
    12: "the EGM session ended by itself, without trace_stop",
    20: "the gripper is not calibrated",
    21: "the gripper target is out of range",
    22: "the gripper instruction failed",
    23: "the gripper stopped more than 2 mm from its target",
}


def gripper_mm(opening_m: float) -> float:
    """The SmartGripper target for a finger opening: per finger, metres -> millimetres."""
    return round(1000.0 * float(opening_m), 2)


class YumiBackend(RobotBackend):
    """The real cell (see the module docstring). ``link`` and ``streams`` are made from
    ``cell`` when not given (tests give their own, on loopback)."""

    def __init__(
        self,
        cell: RealCellConfig,
        robot: RobotConfig,
        camera: FrameSource,
        *,
        dry_run: bool = False,
        link: ControllerLink | None = None,
    ) -> None:
        self.cell = cell
        self.robot = robot
        self.camera = camera
        self.dry_run = dry_run
        self.dry_run_log: list[str] = []
        self.link = link if link is not None else ControllerLink(rws_connection(cell))
        self._lock = threading.Lock()
        self._fault: str | None = None
        self._closed = False
        # the running motion's threads, one per arm it moves
        self._threads: dict[str, threading.Thread] = {}
        self._arm_outcomes: dict[str, MotionOutcome] = {}
        self._cancel = threading.Event()
        self._outcome: MotionOutcome | None = None
        self._t0 = time.monotonic()
        self.streams: dict[str, EgmArmStream] = {}
        self.tasks = tuple(cell.arm(a).task for a in ARMS)
        try:
            why_not = self.link.readiness(self.tasks)
            self._joints = {a: self.link.arm_joints(cell.arm(a).mechunit) for a in ARMS}
            self._fingers = {a: self._read_fingers(a) for a in ARMS}
            if dry_run:
                if why_not:
                    log.warning("dry run: %s (nothing will move anyway)", why_not)
                log.info("dry run: connected to %s; nothing will be sent", self.link.connection.url)
                return
            if why_not:
                raise ControllerError(why_not)
            period = robot.control_period_s
            max_step = np.degrees(
                [
                    lim.max_velocity_rad_s * period
                    for lim in robot.joint_limits.by_controller_joint()
                ]
            )
            for arm in ARMS:
                self.streams[arm] = EgmArmStream(
                    arm, cell.arm(arm).egm_port, cell.egm, max_step, period
                )
        except BackendError:
            # The camera stays the caller's until the backend exists.
            for stream in self.streams.values():
                stream.close()
            self.link.close()
            raise
        log.info(
            "connected to the YuMi at %s (EGM ports: %s)",
            self.link.connection.url,
            ", ".join(f"{a} {s.port}" for a, s in self.streams.items()),
        )

    # -- RAPID commands ----------------------------------------------------------------

    def _rapid(self, arm: str) -> tuple[str, str]:
        return self.cell.arm(arm).task, self.cell.rapid.module

    def _read_fingers(self, arm: str) -> float:
        task, module = self._rapid(arm)
        mm = self.link.read_num(task, module, GRIP_MM)
        return float(np.clip(mm / 1000.0, *FINGER_RANGE_M))

    def _wait_ack(self, arm: str, ack_before: float, timeout_s: float, what: str) -> None:
        """Wait until RAPID has counted the command done (a fault if it does not)."""
        task, module = self._rapid(arm)
        t_end = time.monotonic() + timeout_s
        while self.link.read_num(task, module, ACK) == ack_before:
            if time.monotonic() > t_end:
                raise ControllerError(
                    f"{task} did not finish {what} within {timeout_s:g} s: is TRACE_EGM running?"
                )
            time.sleep(self.cell.rapid.poll_period_s)
        code = self.link.read_num(task, module, ERROR)
        if code != 0:
            meaning = RAPID_ERRORS.get(int(code), "see TRACE_EGM.mod")
            raise ControllerError(f"{task} reported error {code:g} during {what}: {meaning}")

    def _check_idle(self, arm: str) -> float:
        """RAPID's ack count, after checking that the controller is ready (motors on, RAPID
        running: they may have changed since the last command) and that the arm's task takes
        commands. The ack is read first: RAPID clears the command before counting the ack."""
        why_not = self.link.readiness(self.tasks)
        if why_not:
            raise ControllerError(why_not)
        task, module = self._rapid(arm)
        ack = self.link.read_num(task, module, ACK)
        command = self.link.read_num(task, module, COMMAND)
        if command != IDLE:
            raise ControllerError(f"{task} is still busy with command {command:g}")
        return ack

    def _latch(self, message: str) -> MotionOutcome:
        """Stop the backend for good: a running stream ends at its next packet, and nothing is
        sent afterwards."""
        with self._lock:
            if self._fault is None:
                self._fault = message
                log.error("YuMi backend stopped: %s (restart to go on)", message)
            self._cancel.set()
        return MotionOutcome(ExecutionStatus.BACKEND_FAULT, message)

    def _refuse_if_faulted(self) -> MotionOutcome | None:
        if self._closed:
            return MotionOutcome(ExecutionStatus.BACKEND_FAULT, "the YuMi backend is closed")
        if self._fault is not None:
            return MotionOutcome(
                ExecutionStatus.BACKEND_FAULT,
                f"stopped after a fault ({self._fault}); restart to go on",
            )
        return None

    # -- motions -----------------------------------------------------------------------

    supports_bimanual = True

    def start_motion(self, trajectory: JointTrajectory) -> MotionOutcome:
        return self._begin(trajectory)

    def start_bimanual(self, motion: BimanualMotion) -> MotionOutcome:
        return self._begin(motion)

    def _begin(self, motion: JointTrajectory | BimanualMotion) -> MotionOutcome:
        """Start one stream per arm of ``motion``, all at once."""
        trajectories = motion.trajectories if isinstance(motion, BimanualMotion) else (motion,)
        if (refusal := self._refuse_if_faulted()) is not None:
            return refusal
        if (refusal := start_refusal(motion, busy=bool(self._threads))) is not None:
            return refusal
        if self.dry_run:
            for trajectory in trajectories:
                line = (
                    f"{trajectory.arm} arm: {trajectory.n_samples} joint targets over "
                    f"{trajectory.duration_s:.2f} s "
                    f"({'contact' if trajectory.contact else 'free'})"
                )
                if len(trajectories) > 1:
                    line += ", with the other arm at the same time"
                log.info("dry run, not sent: %s", line)
                self.dry_run_log.append(line)
                self._joints[trajectory.arm] = trajectory.goal
            self._outcome = MotionOutcome.success()
            return MotionOutcome.success()
        self._cancel.clear()
        self._outcome = None
        with self._lock:
            self._arm_outcomes = {}
            for trajectory in trajectories:
                targets = to_controller_deg(trajectory.positions_rad)
                self._threads[trajectory.arm] = threading.Thread(
                    target=self._stream, args=(trajectory.arm, targets), daemon=True
                )
            threads = list(self._threads.values())
        for thread in threads:
            thread.start()
        return MotionOutcome.success()

    def _stream(self, arm: str, targets_deg: np.ndarray) -> None:
        """The motion thread: command RAPID, stream, end the session, record the outcome."""
        stream = self.streams[arm]
        task, module = self._rapid(arm)
        try:
            ack = self._check_idle(arm)
            stream.drain()
            self.link.write_num(task, module, COMMAND, RUN_EGM)
            report = stream.follow(targets_deg, self._cancel)
            outcome = report.outcome
            if outcome.status is ExecutionStatus.BACKEND_FAULT:
                outcome = self._latch(outcome.message)
            elif self._fault is not None:
                # Latched elsewhere (the camera, a state read) while this motion ran.
                outcome = MotionOutcome(ExecutionStatus.BACKEND_FAULT, self._fault)
            else:
                self.link.write_num(task, module, STOP, 1)
                hold = report.last_target_deg
                if hold is None:
                    hold = report.last_feedback.joints_deg if report.last_feedback else None
                # Keep answering (RAPID expects it until its ack) while asking RAPID.
                ended = hold is None or stream.hold_until_quiet(
                    hold,
                    self.cell.egm.end_timeout_s,
                    lambda: self.link.read_num(task, module, ACK) != ack,
                    self.cell.rapid.poll_period_s,
                )
                # RAPID's ack is the word that the session is over (it counts it after
                # EGMRunJoint has returned), whether or not the packets have stopped.
                self._wait_ack(arm, ack, self.cell.egm.end_timeout_s, "the EGM session")
                if not ended:
                    log.warning("%s: EGM packets went on after the session ended", task)
        except ControllerError as exc:
            outcome = self._latch(str(exc))
        except Exception as exc:  # a defect must not leave the motion running forever
            log.exception("the %s-arm motion thread failed", arm)
            outcome = self._latch(f"the {arm}-arm motion failed unexpectedly: {exc}")
        with self._lock:
            self._arm_outcomes[arm] = outcome
            del self._threads[arm]
            if not outcome.ok and self._threads:
                # one arm failed: the other stops too, where it is (as the gate assumed)
                self._cancel.set()
            if not self._threads:
                self._outcome = _joint_outcome(self._arm_outcomes, self._fault)

    def motion_status(self) -> MotionStatus:
        with self._lock:
            return MotionStatus(bool(self._threads), self._outcome)

    def _thread_bound_s(self) -> float:
        """The longest the motion thread can take to end once cancelled: every step after the
        stream has its own time limit."""
        egm, rws = self.cell.egm, self.cell.rws.request_timeout_s
        return egm.start_timeout_s + egm.feedback_timeout_s + 2 * egm.end_timeout_s + 12 * rws

    def cancel(self) -> None:
        self._cancel.set()
        with self._lock:
            threads = list(self._threads.values())
        for thread in threads:
            thread.join(timeout=self._thread_bound_s())
            if thread.is_alive():
                log.error("the motion thread did not end within %.1f s", self._thread_bound_s())

    # -- gripper, state, camera ----------------------------------------------------------

    def set_gripper(self, arm: str, opening_m: float) -> MotionOutcome:
        if (refusal := self._refuse_if_faulted()) is not None:
            return refusal
        if arm not in ARMS:
            return MotionOutcome(ExecutionStatus.PRECONDITION_FAILURE, f"unknown arm {arm!r}")
        if self._threads:
            return MotionOutcome(ExecutionStatus.PRECONDITION_FAILURE, "a motion is running")
        mm = gripper_mm(opening_m)
        if self.dry_run:
            line = f"{arm} gripper: fingers to {mm:g} mm"
            log.info("dry run, not sent: %s", line)
            self.dry_run_log.append(line)
            self._fingers[arm] = float(opening_m)
            return MotionOutcome.success()
        task, module = self._rapid(arm)
        try:
            ack = self._check_idle(arm)
            self.link.write_num(task, module, GRIP_MM, mm)
            self.link.write_num(task, module, COMMAND, MOVE_GRIPPER)
            self._wait_ack(arm, ack, self.cell.rapid.command_timeout_s, "the gripper command")
        except ControllerError as exc:
            return self._latch(str(exc))
        self._fingers[arm] = float(opening_m)
        return MotionOutcome.success()

    def joint_state(self) -> dict[str, np.ndarray]:
        if self.dry_run:
            return {arm: q.copy() for arm, q in self._joints.items()}
        joints = {}
        for arm in ARMS:
            fb = self.streams[arm].latest if arm in self._threads else None
            if fb is not None:
                joints[arm] = from_controller(fb.joints_deg[:6], fb.joints_deg[6])
                continue
            try:
                joints[arm] = self.link.arm_joints(self.cell.arm(arm).mechunit)
            except ControllerError as exc:
                self._latch(str(exc))
                raise
        self._joints = joints
        return {arm: q.copy() for arm, q in joints.items()}

    def gripper_state(self) -> dict[str, float]:
        """Each arm's finger opening as RAPID last confirmed it: TRACE_EGM.mod reads the
        fingers back after each move and reports an error when they stopped more than 2 mm
        short (the controller's variable holds the commanded value, not a measurement)."""
        return dict(self._fingers)

    def capture_image(self) -> np.ndarray:
        if self._closed:
            raise BackendError("the YuMi backend is closed")
        try:
            return self.camera.capture()
        except BackendError as exc:
            self._latch(str(exc))
            raise

    def step(self, seconds: float) -> None:
        time.sleep(max(0.0, float(seconds)))

    def now_s(self) -> float:
        return time.monotonic() - self._t0

    def close(self) -> None:
        if self._closed:
            return
        if self._threads:
            self.cancel()
        self._closed = True
        for stream in self.streams.values():
            stream.close()
        self.link.close()
        self.camera.close()


def _joint_outcome(outcomes: dict[str, MotionOutcome], fault: str | None) -> MotionOutcome:
    """How a motion of one or both arms ended: the backend's fault (every fault is latched,
    and its message says where it was), else the failure of the arm that failed rather than
    of the one stopped because of it, else success."""
    if fault is not None:
        return MotionOutcome(ExecutionStatus.BACKEND_FAULT, fault)
    failures = [(arm, outcomes[arm]) for arm in ARMS if arm in outcomes and not outcomes[arm].ok]
    if not failures:
        return MotionOutcome.success()
    stopped = ExecutionStatus.CANCELLED
    arm, outcome = next(((a, o) for a, o in failures if o.status is not stopped), failures[0])
    if len(outcomes) == 1:
        return outcome
    return MotionOutcome(outcome.status, f"{arm} arm: {outcome.message}")


@register_backend("yumi")
def build_yumi_backend(
    *,
    kin: YumiKinematics,
    cfg: RobotConfig,
    cell: RealCellConfig,
    camera: FrameSource,
    dry_run: bool = False,
    link: ControllerLink | None = None,
) -> YumiBackend:
    """The real cell for the factory; the kinematics start at the measured joints."""
    backend = YumiBackend(cell, cfg, camera, dry_run=dry_run, link=link)
    for arm, q in backend.joint_state().items():
        kin.set_arm_joints(arm, q)
    return backend
