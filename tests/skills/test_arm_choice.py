"""Arm choice: the nearer arm that reaches, the other one when it does not."""

from __future__ import annotations

import numpy as np
import pytest

from app.robot.kinematics import IkResult, YumiKinematics
from skills.arm_choice import arm_preference, choose_arm


@pytest.mark.parametrize(("y", "arm"), [(0.3, "left"), (-0.3, "right")])
def test_the_nearer_arm(kin: YumiKinematics, y: float, arm: str) -> None:
    choice = choose_arm(kin, [0.35, y, 0.25], np.pi)
    assert choice.ok and choice.arm == arm
    assert choice.ik is not None and choice.ik.success
    assert arm_preference(kin, [0.35, y])[0] == arm


def test_falls_back_to_the_other_arm(kin: YumiKinematics, monkeypatch: pytest.MonkeyPatch) -> None:
    solve = kin.solve_ik

    def left_fails(arm: str, *args: object, **kwargs: object) -> IkResult:
        if arm == "left":
            return IkResult(arm, None, "blocked", float("inf"), float("inf"), 0)
        return solve(arm, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(kin, "solve_ik", left_fails)
    choice = choose_arm(kin, [0.35, 0.1, 0.25], np.pi)
    assert choice.arm == "right"


def test_neither_arm_reaches(kin: YumiKinematics) -> None:
    choice = choose_arm(kin, [1.5, 0.0, 0.25], np.pi)
    assert not choice.ok
    assert "left arm" in choice.reason and "right arm" in choice.reason
