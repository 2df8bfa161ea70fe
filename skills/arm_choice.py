"""Which arm does a job: the one that reaches the target, preferring the nearer one.

The left arm works the table's left half (world y > 0, seen from the robot), the right arm
the right half. :func:`arm_preference` orders the arms by the target's distance from their
shoulders (the nearer first); :func:`choose_arm` takes the first of them whose IK reaches the
target and falls back to the other when it does not. Skills plan their whole sequence with
each arm in :func:`arm_preference`'s order and keep the first that plans.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.robot.kinematics import ARMS, IkResult, YumiKinematics

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class ArmChoice:
    """The chosen arm and its IK solution, or ``arm`` None and why neither arm reaches."""

    arm: str | None
    ik: IkResult | None
    reason: str

    @property
    def ok(self) -> bool:
        return self.arm is not None


def arm_preference(kin: YumiKinematics, xy: Sequence[float]) -> tuple[str, str]:
    """Both arms, the one whose shoulder is nearer the table point ``xy`` first (ties: by
    side, y >= 0 to the left arm)."""
    p = np.asarray(xy, dtype=float)[:2]
    dist = {arm: float(np.linalg.norm(kin.shoulder(arm)[:2] - p)) for arm in ARMS}
    if np.isclose(dist["left"], dist["right"]):
        first = "left" if p[1] >= 0 else "right"
    else:
        first = min(ARMS, key=dist.__getitem__)
    second = "right" if first == "left" else "left"
    return first, second


def choose_arm(
    kin: YumiKinematics, position: Sequence[float] | np.ndarray, yaw_rad: float
) -> ArmChoice:
    """The preferred arm that reaches ``position`` with the gripper down at ``yaw_rad``."""
    reasons = []
    for arm in arm_preference(kin, position):
        result = kin.solve_ik(arm, position, yaw_rad)
        if result.success:
            return ArmChoice(arm, result, "")
        log.debug("%s arm does not reach %s: %s", arm, np.round(position, 3), result.reason)
        reasons.append(f"{arm} arm: {result.reason}")
    return ArmChoice(None, None, "neither arm reaches the target: " + "; ".join(reasons))
