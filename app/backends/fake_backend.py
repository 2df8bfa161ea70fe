"""An in-memory backend for unit tests: it records every command and moves without physics.

:class:`FakeBackend` keeps both arms' joints and fingers and a clock of its own. A motion
moves the arm to the trajectory's last sample at once (``timed=False``), or along its samples
as :meth:`FakeBackend.step` advances the clock (``timed=True``), so that polling, cancelling
and timeouts can be tested; a bimanual motion moves both arms so, and ends when both have.
:meth:`FakeBackend.fail_next_motion` makes the next motion fail halfway (EXECUTION_FAILURE, the
arm, or both arms, left at the middle). :meth:`FakeBackend.capture_image`
returns the image it was given (or was last shown, :meth:`FakeBackend.show`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

import numpy as np

from app.backends.backend import (
    BackendError,
    ExecutionStatus,
    MotionOutcome,
    MotionStatus,
    RobotBackend,
    start_refusal,
)
from app.backends.factory import register_backend
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.trajectory import BimanualMotion, JointTrajectory

log = logging.getLogger(__name__)


class FakeBackend(RobotBackend):
    """Arms starting at ``joints`` (chain order), grippers closed, clock at 0.

    ``motions`` and ``gripper_commands`` record what was started, in order."""

    def __init__(
        self,
        joints: Mapping[str, np.ndarray],
        *,
        image: np.ndarray | None = None,
        timed: bool = False,
    ) -> None:
        if set(joints) != set(ARMS):
            raise BackendError(f"fake backend: joints for {', '.join(ARMS)} needed, got {joints}")
        self._joints = {arm: np.asarray(joints[arm], dtype=float).copy() for arm in ARMS}
        self._fingers = dict.fromkeys(ARMS, 0.0)
        self._image = np.zeros((8, 8, 3), np.uint8) if image is None else image.copy()
        self._timed = timed
        self._clock = 0.0
        self._active: tuple[JointTrajectory, ...] | None = None
        self._started_at = 0.0
        self._fail_next: str | None = None
        self._fail_at_s: float | None = None
        self._fail_message = ""
        self._outcome: MotionOutcome | None = None
        self._closed = False
        self.motions: list[JointTrajectory] = []
        self.bimanual_motions: list[BimanualMotion] = []
        self.gripper_commands: list[tuple[str, float]] = []

    def show(self, image: np.ndarray) -> None:
        """Make the next captures return ``image`` (a scene that changed)."""
        self._image = image.copy()

    def fail_next_motion(self, message: str = "simulated controller fault") -> None:
        """Make the next motion stop halfway and end EXECUTION_FAILURE with ``message``."""
        self._fail_next = message

    def _check_open(self) -> None:
        if self._closed:
            raise BackendError("fake backend: used after close()")

    supports_bimanual = True

    def start_motion(self, trajectory: JointTrajectory) -> MotionOutcome:
        self._check_open()
        if (refusal := start_refusal(trajectory, busy=self._active is not None)) is not None:
            return refusal
        self.motions.append(trajectory)
        log.debug("fake backend: %s-arm motion of %.3f s", trajectory.arm, trajectory.duration_s)
        return self._begin((trajectory,))

    def start_bimanual(self, motion: BimanualMotion) -> MotionOutcome:
        self._check_open()
        if (refusal := start_refusal(motion, busy=self._active is not None)) is not None:
            return refusal
        self.bimanual_motions.append(motion)
        log.debug("fake backend: bimanual motion of %.3f s", motion.duration_s)
        return self._begin(motion.trajectories)

    def _begin(self, trajectories: tuple[JointTrajectory, ...]) -> MotionOutcome:
        self._active = trajectories
        self._started_at = self._clock
        self._outcome = None
        duration = max(traj.duration_s for traj in trajectories)
        if self._fail_next is not None:
            self._fail_at_s = 0.5 * duration
            self._fail_message, self._fail_next = self._fail_next, None
        if not self._timed:
            self._advance(duration)
        return MotionOutcome.success()

    def _advance(self, elapsed_s: float) -> None:
        """Move the active motion to ``elapsed_s`` after its start; end it at its end or at
        the planned failure."""
        active = self._active
        assert active is not None
        if self._fail_at_s is not None and elapsed_s >= self._fail_at_s:
            for traj in active:
                self._joints[traj.arm] = self._sample(traj, self._fail_at_s)
            self._finish(MotionOutcome(ExecutionStatus.EXECUTION_FAILURE, self._fail_message))
            self._fail_at_s = None
            return
        for traj in active:
            self._joints[traj.arm] = self._sample(traj, elapsed_s)
        if all(elapsed_s >= traj.duration_s for traj in active):
            self._finish(MotionOutcome.success())

    @staticmethod
    def _sample(traj: JointTrajectory, t: float) -> np.ndarray:
        i = int(np.searchsorted(traj.times_s, t, side="right")) - 1
        return traj.positions_rad[min(max(i, 0), traj.n_samples - 1)].copy()

    def _finish(self, outcome: MotionOutcome) -> None:
        self._active = None
        self._outcome = outcome

    def motion_status(self) -> MotionStatus:
        return MotionStatus(self._active is not None, self._outcome)

    def cancel(self) -> None:
        if self._active is not None:
            self._finish(MotionOutcome(ExecutionStatus.CANCELLED, "cancelled on request"))

    def set_gripper(self, arm: str, opening_m: float) -> MotionOutcome:
        self._check_open()
        if arm not in ARMS:
            return MotionOutcome(ExecutionStatus.PRECONDITION_FAILURE, f"unknown arm {arm!r}")
        self.gripper_commands.append((arm, float(opening_m)))
        self._fingers[arm] = float(opening_m)
        return MotionOutcome.success()

    def joint_state(self) -> dict[str, np.ndarray]:
        return {arm: q.copy() for arm, q in self._joints.items()}

    def gripper_state(self) -> dict[str, float]:
        return dict(self._fingers)

    def capture_image(self) -> np.ndarray:
        self._check_open()
        return self._image.copy()

    def step(self, seconds: float) -> None:
        self._check_open()
        self._clock += max(0.0, float(seconds))
        if self._active is not None:
            self._advance(self._clock - self._started_at)

    def now_s(self) -> float:
        return self._clock

    def close(self) -> None:
        self._closed = True


@register_backend("fake")
def build_fake_backend(
    *, kin: YumiKinematics, cfg: RobotConfig, image: np.ndarray | None = None, timed: bool = False
) -> FakeBackend:
    """The fake backend for the factory: both arms at the kinematics' current joints."""
    del cfg  # the fake needs no cell configuration
    return FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS}, image=image, timed=timed)
