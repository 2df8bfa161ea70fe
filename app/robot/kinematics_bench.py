"""Speed of the robot's kinematics: IK, FK and trajectory planning, as named timings.

:func:`kinematics_benchmark` draws ``n`` random targets in the workspace (gripper down,
random yaw) from ``seed`` and times:

- IK cold: from the nominal posture (the restarts included when they are needed), for the arm
  on the target's side or, when that one cannot reach it, the other; only the solving arm's
  call is timed, and targets neither arm reaches count only in the success fraction;
- IK warm: a target 1 cm from a solved one, from that solution (as along a motion);
- FK: one TCP pose;
- a ruckig joint-space move (sampled at the control period, TCP speed checked) from the
  nominal posture to each solution, and a 5 cm straight-line move from it.

Times are wall-clock per call, median and 95th percentile, in milliseconds.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig, load_robot_config
from app.robot.trajectory import plan_joint_move, plan_line_move

log = logging.getLogger(__name__)

T = TypeVar("T")

_WARM_OFFSET_M = 0.01
_LINE_LENGTH_M = 0.05


def _timed_ms(call: Callable[..., T], *args: Any, **kwargs: Any) -> tuple[float, T]:
    """Milliseconds ``call(*args, **kwargs)`` took, and what it returned."""
    t0 = time.perf_counter()
    out = call(*args, **kwargs)
    return 1000.0 * (time.perf_counter() - t0), out


def _stats(name: str, times_ms: list[float]) -> list[tuple[str, float]]:
    if not times_ms:
        return [(f"{name}_median_ms", float("nan")), (f"{name}_p95_ms", float("nan"))]
    return [
        (f"{name}_median_ms", float(np.median(times_ms))),
        (f"{name}_p95_ms", float(np.percentile(times_ms, 95))),
    ]


def kinematics_benchmark(
    n: int, seed: int, cfg: RobotConfig | None = None
) -> list[tuple[str, float]]:
    """``(name, value)`` rows: IK cold and warm, FK, joint and line move planning (median and
    p95, ms) over ``n`` random targets drawn from ``seed``, and the cold IK success fraction."""
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    cfg = cfg if cfg is not None else load_robot_config()
    kin = YumiKinematics(cfg)
    rng = np.random.default_rng(seed)
    ws = cfg.workspace
    lo = np.array([ws.x_min_m, ws.y_min_m, cfg.free_floor_z_m])
    hi = np.array([ws.x_max_m, ws.y_max_m, ws.z_max_m])

    cold, warm, fk, joint_move, line_move = [], [], [], [], []
    solved = 0
    for _ in range(n):
        target = rng.uniform(lo, hi)
        while not ws.holds_xy(float(target[0]), float(target[1])):
            target = rng.uniform(lo, hi)  # drawn again until inside the footprint
        yaw = float(rng.uniform(-np.pi, np.pi))
        # the arm on the target's side, else the other one (near the body, past the middle)
        for arm in ("right", "left") if target[1] <= 0 else ("left", "right"):
            nominal = kin.nominal(arm)
            ms, result = _timed_ms(kin.solve_ik, arm, target, yaw, q_start=nominal)
            if result.success:
                break
        else:
            continue
        solved += 1
        cold.append(ms)
        q = result.q
        step = rng.normal(size=3)
        near = np.clip(target + _WARM_OFFSET_M * step / np.linalg.norm(step), lo, hi)
        ms, _ = _timed_ms(kin.solve_ik, arm, near, yaw, q_start=q)
        warm.append(ms)
        ms, _ = _timed_ms(kin.tcp_pose, arm, q)
        fk.append(ms)
        ms, _ = _timed_ms(plan_joint_move, kin, arm, q, cfg, start=nominal)
        joint_move.append(ms)
        heading = rng.uniform(0, 2 * np.pi)
        end = np.clip(
            target + _LINE_LENGTH_M * np.array([np.cos(heading), np.sin(heading), 0]), lo, hi
        )
        ms, _ = _timed_ms(plan_line_move, kin, arm, end, cfg, start=q)
        line_move.append(ms)
    log.info("kinematics benchmark: %d of %d random targets solved", solved, n)
    rows = [("ik_cold_success_fraction", solved / n)]
    for name, values in (
        ("ik_cold", cold),
        ("ik_warm", warm),
        ("fk", fk),
        ("joint_move_plan", joint_move),
        ("line_move_plan", line_move),
    ):
        rows += _stats(name, values)
    return rows
