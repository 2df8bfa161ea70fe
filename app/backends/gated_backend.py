"""The safety gate in front of a backend: no trajectory reaches the robot unchecked.

:class:`GatedBackend` wraps any :class:`~app.backends.backend.RobotBackend`. Before it passes
a trajectory on it refreshes the kinematics from the inner backend's measured joints (the
gate checks a motion's first sample and the other arm against them) and runs
:func:`~app.robot.safety_gate.check_motion`; a refused motion is answered SAFETY_REFUSED with
the gate's reasons and never reaches the inner backend. A bimanual motion is checked whole
(:func:`~app.robot.safety_gate.check_bimanual`), each arm against the other one moving. A
motion while another one runs, and a gripper opening outside the fingers' travel, are refused
as PRECONDITION_FAILURE.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping

import numpy as np

from app.backends.backend import (
    BackendError,
    ExecutionStatus,
    MotionOutcome,
    MotionStatus,
    RobotBackend,
)
from app.robot.kinematics import ARMS, FINGER_RANGE_M, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.safety_gate import SafetyVerdict, check_bimanual, check_motion
from app.robot.trajectory import BimanualMotion, JointTrajectory

log = logging.getLogger(__name__)


class GatedBackend(RobotBackend):
    """``inner`` behind the safety gate, checked with ``kin`` (whose state this wrapper keeps
    in step with the inner backend's measured joints) and ``cfg``."""

    def __init__(self, inner: RobotBackend, kin: YumiKinematics, cfg: RobotConfig) -> None:
        self.inner = inner
        self.kin = kin
        self.cfg = cfg

    def sync_kinematics(self) -> None:
        """Copy the inner backend's measured joints and finger openings into ``kin``."""
        for arm, q in self.inner.joint_state().items():
            self.kin.set_arm_joints(arm, q)
        for arm, opening in self.inner.gripper_state().items():
            self.kin.set_gripper_opening(arm, float(np.clip(opening, *FINGER_RANGE_M)))

    def start_motion(self, trajectory: JointTrajectory) -> MotionOutcome:
        what = f"the {trajectory.arm}-arm motion"
        refusal = self._refusal(what, lambda: check_motion(trajectory, self.kin, self.cfg))
        return refusal or self.inner.start_motion(trajectory)

    @property
    def supports_bimanual(self) -> bool:  # type: ignore[override]
        return self.inner.supports_bimanual

    def start_bimanual(self, motion: BimanualMotion) -> MotionOutcome:
        if not self.inner.supports_bimanual:
            return self.inner.start_bimanual(motion)  # its own refusal, which says why
        refusal = self._refusal(
            "the bimanual motion", lambda: check_bimanual(motion, self.kin, self.cfg)
        )
        return refusal or self.inner.start_bimanual(motion)

    def _refusal(self, what: str, check: Callable[[], SafetyVerdict]) -> MotionOutcome | None:
        """Why ``what`` cannot be sent (a motion is running, the robot's state cannot be read,
        the gate's ``check`` refuses it), or None when it may."""
        if self.inner.motion_status().running:
            return MotionOutcome(
                ExecutionStatus.PRECONDITION_FAILURE,
                f"a motion is running: {what} must wait for it",
            )
        try:
            self.sync_kinematics()
        except BackendError as exc:
            # Without the measured joints nothing can be checked, so nothing is sent.
            log.error("cannot read the robot's state before a motion: %s", exc)
            return MotionOutcome(ExecutionStatus.BACKEND_FAULT, str(exc))
        verdict = check()
        if not verdict.ok:
            reasons = "; ".join(verdict.reasons)
            log.warning("refused %s before the backend: %s", what, reasons)
            return MotionOutcome(ExecutionStatus.SAFETY_REFUSED, reasons)
        return None

    def motion_status(self) -> MotionStatus:
        return self.inner.motion_status()

    def cancel(self) -> None:
        self.inner.cancel()

    def set_gripper(self, arm: str, opening_m: float) -> MotionOutcome:
        if (refusal := _gripper_refusal(arm, opening_m)) is not None:
            return refusal
        outcome = self.inner.set_gripper(arm, opening_m)
        if outcome.ok:
            self.kin.set_gripper_opening(arm, opening_m)
        return outcome

    def set_grippers(self, openings: Mapping[str, float]) -> MotionOutcome:
        for arm, opening_m in openings.items():
            if (refusal := _gripper_refusal(arm, opening_m)) is not None:
                return refusal
        outcome = self.inner.set_grippers(openings)
        if outcome.ok:
            for arm, opening_m in openings.items():
                self.kin.set_gripper_opening(arm, opening_m)
        return outcome

    def joint_state(self) -> dict[str, np.ndarray]:
        return self.inner.joint_state()

    def gripper_state(self) -> dict[str, float]:
        return self.inner.gripper_state()

    def capture_image(self) -> np.ndarray:
        return self.inner.capture_image()

    def step(self, seconds: float) -> None:
        self.inner.step(seconds)

    def now_s(self) -> float:
        return self.inner.now_s()

    def close(self) -> None:
        self.inner.close()


def _gripper_refusal(arm: str, opening_m: float) -> MotionOutcome | None:
    """Why a gripper command cannot be sent (an unknown arm, an opening outside the fingers'
    travel), or None."""
    if arm not in ARMS:
        return MotionOutcome(
            ExecutionStatus.PRECONDITION_FAILURE,
            f"unknown arm {arm!r} (the arms are {', '.join(ARMS)})",
        )
    lo, hi = FINGER_RANGE_M
    if not np.isfinite(opening_m) or not lo <= opening_m <= hi:
        return MotionOutcome(
            ExecutionStatus.PRECONDITION_FAILURE,
            f"{arm} gripper: finger opening {opening_m} m outside [{lo}, {hi}] m",
        )
    return None
