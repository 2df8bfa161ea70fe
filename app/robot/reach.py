"""How far out the arms reach over the table, measured with the IK, and the workspace
footprint that follows from it.

:func:`far_reach` scans, for each distance ``|y|`` from the robot's midline, outward in x
from the workspace's near edge, and keeps the last x where one arm or the other solves the
IK with the gripper pointing down at every one of the given yaws, at every given height, on
both sides (``+y`` and ``-y``). :func:`suggested_footprint` turns those edges into the
corners of a footprint ``margin_m`` inside them, for ``workspace.footprint_xy_m`` in
robot.yaml (``python run.py reach`` prints both). It says nothing about the near side, the
table's edge there, or what else stands in the cell: a person chooses the footprint; the
gate then holds every motion to it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import RobotConfig, RobotConfigError, check_footprint


@dataclass(frozen=True)
class ReachEdge:
    """The far edge of the reach at distance ``abs_y_m`` from the midline: the largest x
    reached on both sides (None when not even the near edge is), and the x the scan
    stopped at (the first one out of reach)."""

    abs_y_m: float
    far_x_m: float | None
    first_out_m: float


def reach_heights(cfg: RobotConfig) -> tuple[float, float, float]:
    """The heights the footprint must hold at: the contact floor, half way up, the top."""
    low, top = cfg.contact_floor_z_m, cfg.workspace.z_max_m
    return low, 0.5 * (low + top), top


def _reached(kin: YumiKinematics, xyz: np.ndarray, yaws: Sequence[float]) -> bool:
    """Whether one arm or the other (the target's side first) reaches ``xyz`` at every yaw."""
    order = ("right", "left") if xyz[1] <= 0 else ("left", "right")
    for yaw in yaws:
        if not any(kin.solve_ik(arm, xyz, yaw, q_start=kin.nominal(arm)).success for arm in order):
            return False
    return True


def far_reach(
    kin: YumiKinematics,
    cfg: RobotConfig,
    abs_ys_m: Sequence[float],
    *,
    step_m: float = 0.01,
    x_start_m: float | None = None,
    x_limit_m: float = 1.0,
    yaws: Sequence[float] | None = None,
    heights_m: Sequence[float] | None = None,
) -> list[ReachEdge]:
    """The far edge of the reach at each of ``abs_ys_m`` (see the module docstring), scanned
    from ``x_start_m`` (the workspace's near edge ``cfg.workspace.x_min_m`` unless given) out
    to ``x_limit_m`` in steps of ``step_m``; six yaws (every 60 degrees) and
    :func:`reach_heights` unless given."""
    if step_m <= 0.0:
        raise ValueError(f"the scan's step must be positive, got {step_m}")
    yaws = tuple(np.arange(6) * np.pi / 3) if yaws is None else tuple(yaws)
    heights = reach_heights(cfg) if heights_m is None else tuple(heights_m)
    x0 = cfg.workspace.x_min_m if x_start_m is None else float(x_start_m)
    xs = x0 + step_m * np.arange(int(np.floor((x_limit_m - x0) / step_m + 1e-9)) + 1)
    edges: list[ReachEdge] = []
    for abs_y in abs_ys_m:
        far: float | None = None
        first_out = float(xs[-1]) + step_m
        for x in xs:
            ok = all(
                _reached(kin, np.array([x, side * abs_y, z]), yaws)
                for side in (1.0, -1.0)
                for z in heights
            )
            if not ok:
                first_out = float(x)
                break
            far = float(x)
        edges.append(ReachEdge(float(abs_y), far, first_out))
    return edges


@dataclass(frozen=True)
class SuggestedFootprint:
    """Corners for ``workspace.footprint_xy_m``, in order round it (anticlockwise seen from
    above), and the least distance, over the ``|y|`` measured, between its far edge and the
    far edge reached."""

    corners: tuple[tuple[float, float], ...]
    least_margin_m: float


def suggested_footprint(
    edges: Sequence[ReachEdge], near_x_m: float, margin_m: float
) -> SuggestedFootprint:
    """A footprint symmetric about the midline: along the near edge ``near_x_m`` between the
    widest reached ``|y|`` on either side, and ``margin_m`` inside the far edge at each
    ``|y|`` reached, less the corners that would make it not convex (where the reach dents
    in, the footprint's edge runs across the dent, nearer the reach there by the dent's
    depth: :attr:`SuggestedFootprint.least_margin_m` says how near). :class:`RobotConfigError`
    when nothing is reached, or the footprint would reach past the measured edge."""
    reached = sorted((e for e in edges if e.far_x_m is not None), key=lambda e: e.abs_y_m)
    if not reached:
        raise RobotConfigError("nothing is reached: no footprint can be suggested")
    half = [(e.abs_y_m, float(e.far_x_m) - margin_m) for e in reached if e.far_x_m is not None]
    # the far edge as x(y) must be concave over both sides: drop each corner under the
    # chord of its neighbours (on the midline, its neighbours are its mirror images) until
    # none is
    dented = True
    while dented and len(half) > 2:
        dented = False
        for k in range(len(half) - 1):
            (y1, x1), (y2, x2) = half[k], half[k + 1]
            if k == 0:
                under = y1 == 0.0 and x1 < x2 - 1e-12
            else:
                y0, x0 = half[k - 1]
                under = x1 < x0 + (x2 - x0) * (y1 - y0) / (y2 - y0) - 1e-12
            if under:
                del half[k]
                dented = True
                break
    ys = np.array([y for y, _ in half])
    xs = np.array([x for _, x in half])
    least = min(float(e.far_x_m) - float(np.interp(e.abs_y_m, ys, xs)) for e in reached)
    if least < 0.0:
        raise RobotConfigError(
            f"the suggested footprint would reach {-least:.3f} m past the measured edge: "
            "measure at finer |y| or give a larger margin"
        )
    widest = float(ys[-1])
    right = [(x, -y) for y, x in reversed(half) if y > 0.0]
    left = [(x, y) for y, x in half if y > 0.0]
    middle = [(x, 0.0) for y, x in half if y == 0.0]
    corners = [(near_x_m, -widest), *right, *middle, *left, (near_x_m, widest)]
    rounded = _without_straight_corners(
        [(round(float(x), 3), round(float(y), 3)) for x, y in corners]
    )
    check_footprint(rounded, "the suggested footprint")
    return SuggestedFootprint(rounded, least)


def _without_straight_corners(
    corners: list[tuple[float, float]],
) -> tuple[tuple[float, float], ...]:
    """``corners`` less those on the straight line between their neighbours."""
    kept = list(corners)
    k = 0
    while len(kept) > 3 and k < len(kept):
        (x0, y0), (x1, y1), (x2, y2) = kept[k - 1], kept[k], kept[(k + 1) % len(kept)]
        if abs((x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1)) < 1e-9:
            del kept[k]
        else:
            k += 1
    return tuple(kept)
