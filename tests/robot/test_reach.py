"""The arms' reach over the table, measured with the IK, and the footprint suggested from it."""

from __future__ import annotations

import numpy as np
import pytest

from app.robot.kinematics import YumiKinematics
from app.robot.reach import ReachEdge, far_reach, suggested_footprint
from app.robot.robot_config import RobotConfig, RobotConfigError, check_footprint


def _edges(pairs: list[tuple[float, float | None]]) -> list[ReachEdge]:
    return [ReachEdge(y, x, (x or 0.0) + 0.01) for y, x in pairs]


def _far_x(corners, abs_y: float) -> float:
    """The polygon's far edge at ``abs_y`` (its corners' x against y, interpolated)."""
    far = sorted((y, x) for x, y in corners if x > 0.2)
    ys, xs = zip(*far, strict=True)
    return float(np.interp(abs_y, ys, xs))


def test_the_suggested_footprint_is_convex_symmetric_and_inside_the_reach() -> None:
    reach = [(0.0, 0.66), (0.1, 0.66), (0.2, 0.64), (0.3, 0.60), (0.4, 0.52)]
    suggested = suggested_footprint(_edges(reach), 0.15, 0.02)
    corners = suggested.corners
    check_footprint(corners, "test")
    assert corners[0] == (0.15, -0.4) and corners[-1] == (0.15, 0.4)
    assert sorted((x, abs(y)) for x, y in corners) == sorted(
        (x, abs(y)) for x, y in [(x, -y) for x, y in corners]
    )
    for y, x in reach:
        assert _far_x(corners, y) == pytest.approx(x - 0.02)
        assert _far_x(corners, -y) == pytest.approx(x - 0.02)
    assert suggested.least_margin_m == pytest.approx(0.02)
    # the far edge is straight from -0.1 to 0.1 m: no corner on the midline
    assert (0.64, 0.0) not in corners and (0.64, 0.1) in corners and (0.64, -0.1) in corners


def test_where_the_reach_dents_in_the_footprint_runs_across_and_says_how_near() -> None:
    # shorter on the midline than beside it, and a dent at 0.2 m
    reach = [(0.0, 0.66), (0.1, 0.67), (0.2, 0.635), (0.3, 0.63), (0.4, 0.55)]
    suggested = suggested_footprint(_edges(reach), 0.15, 0.02)
    check_footprint(suggested.corners, "test")
    # the chord from 0.1 to 0.3 passes 0.005 m inside the reach at 0.2; the midline 0.01
    assert suggested.least_margin_m == pytest.approx(0.005)
    assert _far_x(suggested.corners, 0.0) == pytest.approx(0.65)
    for y, x in reach:
        assert _far_x(suggested.corners, y) <= x - 0.005 + 1e-9
    # a dent deeper than the margin would put the footprint past the reach
    with pytest.raises(RobotConfigError, match="past the measured edge"):
        suggested_footprint(_edges([(0.0, 0.66), (0.2, 0.55), (0.4, 0.60)]), 0.15, 0.02)
    with pytest.raises(RobotConfigError, match="nothing is reached"):
        suggested_footprint(_edges([(0.0, None)]), 0.15, 0.02)


def test_the_shipped_footprint_lies_inside_the_measured_reach(
    kin: YumiKinematics, cfg: RobotConfig
) -> None:
    """On the midline and near the side edge, the reach measured with the IK (both sides,
    six yaws, three heights) runs on past the footprint's far edge, and ends."""
    ws = cfg.workspace
    edges = far_reach(kin, cfg, [0.0, 0.45], step_m=0.02, x_start_m=0.51, x_limit_m=0.80)
    for edge in edges:
        footprint_far = min(ws.far_edge_x_m(edge.abs_y_m), ws.far_edge_x_m(-edge.abs_y_m))
        assert edge.far_x_m is not None and edge.far_x_m >= footprint_far + 0.01
        assert edge.first_out_m < 0.80
    with pytest.raises(ValueError, match="step"):
        far_reach(kin, cfg, [0.0], step_m=0.0)
