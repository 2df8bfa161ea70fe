"""Loading and validating robot_config/robot.yaml (app/robot/robot_config.py).

Every key is required; unknown, missing, mistyped and out-of-range keys, inconsistent values
and limits beyond the URDF's are refused with a one-line RobotConfigError naming the key.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from app.errors import ConfigError, TraceError
from app.robot.robot_config import (
    CONFIG_DIR,
    DEFAULT_ROBOT_CONFIG,
    RobotConfig,
    RobotConfigError,
    load_robot_config,
)


@pytest.fixture(scope="module")
def shipped() -> dict[str, Any]:
    return yaml.safe_load(DEFAULT_ROBOT_CONFIG.read_text(encoding="utf-8"))


def write(tmp_path: Path, data: Any) -> Path:
    """``data`` as a config file next to a copy of the URDF (the file names it relatively)."""
    (tmp_path / "yumi.urdf").write_bytes((CONFIG_DIR / "yumi.urdf").read_bytes())
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def edited(shipped: dict[str, Any], keys: str, value: Any) -> dict[str, Any]:
    """The shipped config with the dotted key set to ``value`` (``...`` deletes it)."""
    data = copy.deepcopy(shipped)
    *path, last = keys.split(".")
    node = data
    for k in path:
        node = node[k]
    if value is ...:
        del node[last]
    else:
        node[last] = value
    return data


def refused(tmp_path: Path, data: Any) -> str:
    with pytest.raises(RobotConfigError) as info:
        load_robot_config(write(tmp_path, data))
    message = str(info.value)
    assert "\n" not in message
    return message


def test_shipped_config_loads_with_every_section(shipped: dict[str, Any]) -> None:
    cfg = load_robot_config()
    assert isinstance(cfg, RobotConfig)
    assert set(shipped) == {f.name for f in dataclasses.fields(RobotConfig)}
    assert Path(cfg.urdf_file).is_absolute() and Path(cfg.urdf_file).is_file()
    assert cfg.contact_floor_z_m < cfg.free_floor_z_m
    ws = cfg.workspace
    # the footprint is the reachable part of the 0.55 x 1.0 m cable area: its far corners
    # are cut off
    assert (ws.x_min_m, ws.x_max_m, ws.y_min_m, ws.y_max_m) == (0.15, 0.65, -0.5, 0.5)
    grid = np.array(
        [[x, y] for x in np.linspace(0.15, 0.70, 56) for y in np.linspace(-0.5, 0.5, 101)]
    )
    share = float(np.mean(ws.inside_depth_m(grid) >= 0))
    assert 0.80 < share < 0.87
    assert not ws.holds_xy(0.60, 0.45) and not ws.holds_xy(0.60, -0.45)
    assert ws.holds_xy(0.60, 0.0) and ws.holds_xy(0.15, 0.5) and ws.holds_xy(0.30, -0.5, 0.0)
    assert not ws.holds_xy(0.30, -0.5, 0.01)
    # the far edge, line by line: 0.65 m out in the middle, 0.53 at 0.45 m to either side
    assert ws.far_edge_x_m(0.0) == pytest.approx(0.65)
    assert ws.far_edge_x_m(0.45) == pytest.approx(0.53) == ws.far_edge_x_m(-0.45)
    assert ws.far_edge_x_m(0.5) == pytest.approx(0.49) and ws.far_edge_x_m(0.6) is None


def test_robot_config_error_is_a_trace_error() -> None:
    assert issubclass(RobotConfigError, ConfigError)
    assert issubclass(RobotConfigError, TraceError)


@pytest.mark.parametrize(
    ("keys", "value", "expected"),
    [
        ("table.surface_z_m", ..., "missing key(s) surface_z_m"),
        ("ik", ..., "missing key(s) ik"),
        ("floor.floor_m", 0.1, "unknown key(s) floor_m"),
        ("ik.max_iterations", 10.5, "ik.max_iterations: expected an integer"),
        ("ik.restarts", True, "ik.restarts: expected an integer"),
        ("cartesian.line_speed_m_s", "fast", "cartesian.line_speed_m_s: expected a number"),
        ("urdf_file", 3, "urdf_file: expected a non-empty string"),
        ("control_period_s", 0.0, "control_period_s: 0.0 is outside the allowed range"),
        ("joint_limits.joint_4.max_jerk_rad_s3", -1, "max_jerk_rad_s3: -1.0 is outside"),
        ("nominal_posture.left", [1, 2], "nominal_posture.left: expected a mapping"),
        ("joint_limits.joint_8", {}, "unknown key(s) joint_8"),
    ],
)
def test_bad_keys_are_refused(
    tmp_path: Path, shipped: dict[str, Any], keys: str, value: Any, expected: str
) -> None:
    assert expected in refused(tmp_path, edited(shipped, keys, value))


@pytest.mark.parametrize(
    ("keys", "value", "expected"),
    [
        ("workspace.footprint_xy_m", [[0.2, 0.1], [0.5, 0.1]], "needs at least 3 corners"),
        (
            "workspace.footprint_xy_m",
            [[0.2, -0.3], [0.5, 0.3], [0.5, -0.3], [0.2, 0.3]],
            "must go once round a convex polygon",
        ),
        (
            "workspace.footprint_xy_m",
            [[0.2, -0.3], [0.5, -0.3], [0.3, 0.0], [0.5, 0.3], [0.2, 0.3]],
            "must go once round a convex polygon",
        ),
        (
            "workspace.footprint_xy_m",
            [[0.2, -0.3], [0.5, -0.3], [0.5, -0.3], [0.2, 0.3]],
            "two neighbouring corners are the same point",
        ),
        ("workspace.footprint_xy_m", [[0.2, 0.1, 0.3]], "expected 2 values, got 3"),
        ("workspace.z_min_m", 0.5, "workspace.z_min_m (0.5) must be below z_max_m"),
        ("floor.push_height_m", 0.05, "push_height_m (0.05) must be below free_move_clearance_m"),
        ("workspace.z_min_m", 0.21, "workspace.z_min_m (0.21) is above the contact floor"),
        ("workspace.z_max_m", 0.22, "must be above the free-move floor"),
        ("cartesian.line_speed_m_s", 0.5, "line_speed_m_s (0.5) exceeds tcp_speed_limit_m_s"),
        (
            "joint_limits.joint_2.max_velocity_rad_s",
            3.5,
            "exceeds the URDF's 3.14159 rad/s for yumi_joint_2_",
        ),
        (
            "nominal_posture.right.joint_2_rad",
            1.0,
            "nominal_posture.right.joint_2_rad (1.0) is outside yumi_joint_2_r's limits",
        ),
        ("urdf_file", "missing.urdf", "missing.urdf not found"),
    ],
)
def test_inconsistent_values_are_refused(
    tmp_path: Path, shipped: dict[str, Any], keys: str, value: Any, expected: str
) -> None:
    assert expected in refused(tmp_path, edited(shipped, keys, value))


def test_files_that_are_not_configs_are_refused(tmp_path: Path) -> None:
    assert "expected a mapping" in refused(tmp_path, [1, 2, 3])
    broken = tmp_path / "broken.yaml"
    broken.write_text("table: [unclosed\n", encoding="utf-8")
    with pytest.raises(RobotConfigError, match="not valid YAML"):
        load_robot_config(broken)
    with pytest.raises(RobotConfigError, match="not found"):
        load_robot_config(tmp_path / "absent.yaml")


def test_a_urdf_without_the_yumi_joints_is_refused(tmp_path: Path, shipped: dict[str, Any]) -> None:
    path = write(tmp_path, shipped)
    (tmp_path / "yumi.urdf").write_text('<robot name="empty"><link name="a"/></robot>')
    with pytest.raises(RobotConfigError, match="has no revolute joint yumi_joint_1_"):
        load_robot_config(path)
