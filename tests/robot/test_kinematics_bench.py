"""The kinematics speed measurement (app/robot/kinematics_bench.py): named, finite timings,
reproducible targets from the seed. Speed itself is reported, not asserted."""

from __future__ import annotations

import math

import pytest

from app.robot.kinematics_bench import kinematics_benchmark
from app.robot.robot_config import RobotConfig


def test_benchmark_reports_every_timing(cfg: RobotConfig) -> None:
    rows = dict(kinematics_benchmark(6, seed=2, cfg=cfg))
    stages = ("ik_cold", "ik_warm", "fk", "joint_move_plan", "line_move_plan")
    assert set(rows) == {"ik_cold_success_fraction"} | {
        f"{s}_{stat}_ms" for s in stages for stat in ("median", "p95")
    }
    assert rows["ik_cold_success_fraction"] == 1.0
    for stage in stages:
        assert 0 < rows[f"{stage}_median_ms"] <= rows[f"{stage}_p95_ms"] < math.inf


def test_benchmark_needs_a_target() -> None:
    with pytest.raises(ValueError, match="at least 1"):
        kinematics_benchmark(0, seed=0)
