"""The robot backend interface: every motion of the cell goes through a :class:`RobotBackend`.

One interface serves the pybullet cell, the real YuMi and the test fakes. It is a polling
interface, because the behaviour tree polls: :meth:`RobotBackend.start_motion` hands a
trajectory over and returns at once (accepted, or refused with a typed outcome);
:meth:`RobotBackend.motion_status` says whether it is still running and, once it is not, how
it ended; :meth:`RobotBackend.cancel` stops it. :meth:`RobotBackend.execute` is the blocking
form built on those three and :meth:`RobotBackend.step`.

The backend has its own clock (:meth:`RobotBackend.now_s`, :meth:`RobotBackend.step`):
simulated time in simulation, where ``step`` advances the physics, and wall time on the real
robot, where ``step`` waits. One motion runs at a time. Either one arm's
(:meth:`RobotBackend.start_motion`: the safety gate checks it against the other arm where it
is now, which holds only while that arm stands still), or, on a backend whose
:attr:`RobotBackend.supports_bimanual` is true, both arms' together
(:meth:`RobotBackend.start_bimanual`: a :class:`~app.robot.trajectory.BimanualMotion`,
checked as a whole). The other backends refuse bimanual motions with a PRECONDITION_FAILURE
that says so; callers ask ``supports_bimanual`` first and move the arms in turn where it is
false.

Gripper commands (:meth:`RobotBackend.set_gripper`) are blocking: the fingers' travel is short
and the behaviour tree gains nothing from polling it.

Backends never check motions themselves: :class:`~app.backends.gated_backend.GatedBackend`
puts the safety gate in front of them, and :func:`~app.backends.factory.make_backend` only
hands out gated backends.
"""

from __future__ import annotations

import enum
import logging
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from app.errors import TraceError
from app.robot.kinematics import ARMS
from app.robot.trajectory import BimanualMotion, JointTrajectory

log = logging.getLogger(__name__)


class BackendError(TraceError):
    """A backend cannot be made or used: an unknown kind, a missing dependency."""


class ExecutionStatus(enum.Enum):
    """How a motion, a gripper command or a skill ended."""

    SUCCESS = "success"
    #: the request does not fit the robot's state (busy, wrong arm, opening out of range)
    PRECONDITION_FAILURE = "precondition failure"
    #: no IK solution or no trajectory for some part of it
    PLANNING_FAILURE = "planning failure"
    #: the safety gate refused it; nothing moved
    SAFETY_REFUSED = "safety refused"
    #: the robot failed while moving (a fault, a collision, a controller error)
    EXECUTION_FAILURE = "execution failure"
    #: stopped on request
    CANCELLED = "cancelled"
    #: the backend cannot go on (lost connection, emergency stop, motors off): nothing more is
    #: sent until the user restarts
    BACKEND_FAULT = "backend fault"


@dataclass(frozen=True)
class MotionOutcome:
    """A typed outcome and a message that says why (empty on success)."""

    status: ExecutionStatus
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status is ExecutionStatus.SUCCESS

    @classmethod
    def success(cls) -> MotionOutcome:
        return cls(ExecutionStatus.SUCCESS)


def start_refusal(motion: JointTrajectory | BimanualMotion, busy: bool) -> MotionOutcome | None:
    """Why a backend cannot start ``motion`` (a motion is already running, an arm is not one
    of the robot's, a bimanual motion's sides are not its left and right arms), or None
    when it can."""
    if busy:
        return MotionOutcome(ExecutionStatus.PRECONDITION_FAILURE, "a motion is running")
    if isinstance(motion, BimanualMotion):
        if (motion.left.arm, motion.right.arm) != ("left", "right"):
            return MotionOutcome(
                ExecutionStatus.PRECONDITION_FAILURE,
                f"a bimanual motion moves the left and the right arm, got "
                f"{motion.left.arm!r} and {motion.right.arm!r}",
            )
        return None
    if motion.arm not in ARMS:
        return MotionOutcome(ExecutionStatus.PRECONDITION_FAILURE, f"unknown arm {motion.arm!r}")
    return None


@dataclass(frozen=True)
class MotionStatus:
    """What :meth:`RobotBackend.motion_status` reports: whether a motion is running and, when
    none is, how the last one ended (``None`` before the first)."""

    running: bool
    outcome: MotionOutcome | None


class FrameSource(Protocol):
    """Something that takes pictures: a camera (the real cell's UVC camera), a test's frames."""

    def capture(self) -> np.ndarray:
        """One RGB frame (H, W, 3) uint8."""
        ...

    def close(self) -> None: ...


class RobotBackend(ABC):
    """The abstract robot cell. Joint vectors are one arm's seven joints in chain order
    (see :mod:`app.robot.kinematics`); finger openings are per finger, metres."""

    @abstractmethod
    def start_motion(self, trajectory: JointTrajectory) -> MotionOutcome:
        """Start moving ``trajectory.arm`` along ``trajectory`` and return at once: SUCCESS
        when the motion was accepted and started, or why it was not (nothing moves then)."""

    #: Whether :meth:`start_bimanual` can move both arms at once on this backend.
    supports_bimanual: bool = False

    def start_bimanual(self, motion: BimanualMotion) -> MotionOutcome:
        """Start moving both arms along ``motion`` and return at once, as
        :meth:`start_motion`; the motion ends when both arms have ended, or as soon as one
        fails (both then hold where they are). Refused here: this backend moves one arm at
        a time."""
        del motion
        return MotionOutcome(
            ExecutionStatus.PRECONDITION_FAILURE,
            f"{type(self).__name__} moves one arm at a time: no bimanual motion",
        )

    @abstractmethod
    def motion_status(self) -> MotionStatus:
        """The state of the current (or last) motion."""

    @abstractmethod
    def cancel(self) -> None:
        """Stop the running motion, if any; it then ends CANCELLED."""

    @abstractmethod
    def set_gripper(self, arm: str, opening_m: float) -> MotionOutcome:
        """Move the arm's fingers to ``opening_m`` per finger and wait until they are there."""

    def set_grippers(self, openings: Mapping[str, float]) -> MotionOutcome:
        """Move several arms' fingers (``{arm: opening_m}``) and wait until all are there;
        the first failure ends it. Here one arm after the other; a backend that can move
        both grippers at once does so."""
        for arm, opening_m in openings.items():
            outcome = self.set_gripper(arm, opening_m)
            if not outcome.ok:
                return outcome
        return MotionOutcome.success()

    @abstractmethod
    def joint_state(self) -> dict[str, np.ndarray]:
        """Each arm's measured joints: ``{"left": (7,), "right": (7,)}``, chain order."""

    @abstractmethod
    def gripper_state(self) -> dict[str, float]:
        """Each arm's measured finger opening, metres."""

    @abstractmethod
    def capture_image(self) -> np.ndarray:
        """An overhead RGB image (H, W, 3) uint8, with the arms out of view."""

    @abstractmethod
    def step(self, seconds: float) -> None:
        """Let ``seconds`` of backend time pass (simulate them, or wait)."""

    @abstractmethod
    def now_s(self) -> float:
        """The backend clock, seconds."""

    @abstractmethod
    def close(self) -> None:
        """Release the backend (disconnect, stop the simulation); it is unusable afterwards."""

    def execute(
        self, trajectory: JointTrajectory, *, poll_s: float = 0.004, timeout_s: float | None = None
    ) -> MotionOutcome:
        """Run ``trajectory`` to its end (blocking): start it, then step the backend clock by
        ``poll_s`` until it ends. Past ``timeout_s`` of backend time (default: twice the
        trajectory's duration plus a second) the motion is cancelled and EXECUTION_FAILURE
        returned."""
        started = self.start_motion(trajectory)
        if not started.ok:
            return started
        limit = 2.0 * trajectory.duration_s + 1.0 if timeout_s is None else timeout_s
        t0 = self.now_s()
        while True:
            status = self.motion_status()
            if not status.running:
                assert status.outcome is not None
                return status.outcome
            if self.now_s() - t0 > limit:
                self.cancel()
                log.warning("%s-arm motion still running after %.1f s", trajectory.arm, limit)
                return MotionOutcome(
                    ExecutionStatus.EXECUTION_FAILURE,
                    f"the {trajectory.arm}-arm motion did not end within {limit:.1f} s",
                )
            self.step(poll_s)

    def __enter__(self) -> RobotBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
