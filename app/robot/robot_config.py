"""Typed, validated robot cell configuration, loaded from ``robot_config/robot.yaml``.

The file holds what the kinematics, the trajectory planner and the safety gate need: where
the table and the allowed TCP region are, the floors, the trajectory limits, the nominal arm
posture and the IK settings. Every key is required and carries its unit in its name; unknown,
missing, mistyped and out-of-range keys are refused with a one-line :class:`RobotConfigError`
that names the file and the key. Values that must agree with each other or with the URDF
(a convex footprint, ``z_min < z_max``, trajectory velocities at most the URDF's, a nominal
posture inside the joint limits) are checked too.

Joints are numbered as the controller numbers them (``joint_1`` .. ``joint_7``, RAPID/EGM
order), the same for both arms; :mod:`app.robot.kinematics` maps them onto the chain.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from app.config_schema import bounded, build_section, read_yaml
from app.errors import ConfigError

CONFIG_DIR = Path(__file__).resolve().parent.parent.parent / "robot_config"
DEFAULT_ROBOT_CONFIG = CONFIG_DIR / "robot.yaml"

#: Controller joint numbers, in the order the config lists them.
CONTROLLER_JOINTS = (1, 2, 3, 4, 5, 6, 7)
ARM_SUFFIXES = {"left": "l", "right": "r"}


class RobotConfigError(ConfigError):
    """The robot configuration file is missing, malformed, or holds an invalid value."""


@dataclass(frozen=True)
class TableConfig:
    """The table the cables lie on, in the world frame (the URDF's ``world`` link)."""

    surface_z_m: float = bounded(-1.0, 2.0, "height of the table top")


@dataclass(frozen=True)
class WorkspaceConfig:
    """The region, in the world frame, that every TCP sample of every motion must stay inside:
    a convex footprint on the table (its corners ``(x, y)`` in order round it) between two
    heights. ``x_min_m`` .. ``y_max_m`` are the footprint's bounds."""

    footprint_xy_m: tuple[tuple[float, float], ...] = bounded(
        -2.0, 2.0, "corners (x, y) of the convex footprint, in order round it"
    )
    z_min_m: float = bounded(-1.0, 3.0, "bottom, at most the contact floor")
    z_max_m: float = bounded(-1.0, 3.0, "top")

    @property
    def x_min_m(self) -> float:
        return min(p[0] for p in self.footprint_xy_m)

    @property
    def x_max_m(self) -> float:
        return max(p[0] for p in self.footprint_xy_m)

    @property
    def y_min_m(self) -> float:
        return min(p[1] for p in self.footprint_xy_m)

    @property
    def y_max_m(self) -> float:
        return max(p[1] for p in self.footprint_xy_m)

    @cached_property
    def _inward_normals(self) -> np.ndarray:
        """Each edge's unit normal (E, 2), pointing into the footprint (to the left of the
        edge when the corners go anticlockwise)."""
        corners = np.asarray(self.footprint_xy_m, dtype=float)
        edges = np.roll(corners, -1, axis=0) - corners
        sign = 1.0 if _signed_area(corners) > 0 else -1.0
        normals = sign * np.column_stack([-edges[:, 1], edges[:, 0]])
        return normals / np.linalg.norm(normals, axis=1, keepdims=True)

    def inside_depth_m(self, xy: np.ndarray) -> np.ndarray:
        """How far each table point of ``xy`` (N, 2) lies inside the footprint, metres: the
        distance to the nearest edge's line, negative outside."""
        corners = np.asarray(self.footprint_xy_m, dtype=float)
        pts = np.atleast_2d(np.asarray(xy, dtype=float))
        depth = np.einsum("nek,ek->ne", pts[:, None, :] - corners[None], self._inward_normals)
        return depth.min(axis=1)

    def far_edge_x_m(self, y_m: float) -> float | None:
        """The largest x of the footprint on the line at ``y_m`` (None where the line misses
        it): where that line crosses the footprint's edges."""
        corners = np.asarray(self.footprint_xy_m, dtype=float)
        crossings = []
        for (x0, y0), (x1, y1) in zip(corners, np.roll(corners, -1, axis=0), strict=True):
            if min(y0, y1) <= y_m <= max(y0, y1):
                if y0 == y1:
                    crossings += [x0, x1]
                else:
                    crossings.append(x0 + (x1 - x0) * (y_m - y0) / (y1 - y0))
        return float(max(crossings)) if crossings else None

    def holds_xy(self, x_m: float, y_m: float, margin_m: float = 0.0) -> bool:
        """Whether the table point (x, y) lies inside the footprint, at least ``margin_m``
        from its edges."""
        return bool(self.inside_depth_m(np.array([[x_m, y_m]]))[0] >= margin_m - 1e-12)

    def outside_text(self, what: str, x_m: float, y_m: float) -> str | None:
        """Why the table point (x, y) cannot be acted on, naming it as ``what``, or None
        when it lies inside the footprint."""
        if self.holds_xy(x_m, y_m):
            return None
        return (
            f"{what} lies at ({x_m:.3f}, {y_m:.3f}) m on the table, outside the workspace "
            f"({self.footprint_text()})"
        )

    def holds(self, points: np.ndarray) -> np.ndarray:
        """Which of the points (N, 3) lie inside the region (footprint and heights)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        return (
            (self.inside_depth_m(pts[:, :2]) >= -1e-12)
            & (pts[:, 2] >= self.z_min_m)
            & (pts[:, 2] <= self.z_max_m)
        )

    def footprint_text(self) -> str:
        """The footprint for messages: ``x [a, b], y [c, d] m``, and ``less the corners beyond
        the arms' reach`` where it is not the whole rectangle of its bounds."""
        box = (self.x_max_m - self.x_min_m) * (self.y_max_m - self.y_min_m)
        area = abs(_signed_area(np.asarray(self.footprint_xy_m, dtype=float)))
        cut = "" if area >= box * (1 - 1e-9) else ", less the corners beyond the arms' reach"
        return (
            f"x [{self.x_min_m:.2f}, {self.x_max_m:.2f}], "
            f"y [{self.y_min_m:.2f}, {self.y_max_m:.2f}] m{cut}"
        )


def _signed_area(corners: np.ndarray) -> float:
    """The shoelace area of the polygon ``corners`` (N, 2): positive when anticlockwise."""
    x, y = corners[:, 0], corners[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


@dataclass(frozen=True)
class FloorConfig:
    """How low the TCP may go, as heights above the table top."""

    free_move_clearance_m: float = bounded(0.0, 0.5, "lowest TCP height in free moves")
    push_height_m: float = bounded(0.0, 0.1, "lowest TCP height in contact moves")


@dataclass(frozen=True)
class JointMotionLimits:
    """Limits a trajectory respects for one joint."""

    max_velocity_rad_s: float = bounded(0.01, 7.0, "at most the URDF's velocity limit")
    max_acceleration_rad_s2: float = bounded(0.1, 100.0, "acceleration limit")
    max_jerk_rad_s3: float = bounded(1.0, 5000.0, "jerk limit")


@dataclass(frozen=True)
class ArmJointLimits:
    """Trajectory limits per joint, controller numbering, the same for both arms."""

    joint_1: JointMotionLimits
    joint_2: JointMotionLimits
    joint_3: JointMotionLimits
    joint_4: JointMotionLimits
    joint_5: JointMotionLimits
    joint_6: JointMotionLimits
    joint_7: JointMotionLimits

    def by_controller_joint(self) -> tuple[JointMotionLimits, ...]:
        """The seven limits in controller order 1..7."""
        return tuple(getattr(self, f"joint_{k}") for k in CONTROLLER_JOINTS)


@dataclass(frozen=True)
class JointPosture:
    """One arm's joint values, controller numbering."""

    joint_1_rad: float = bounded(-5.1, 5.1, "joint 1")
    joint_2_rad: float = bounded(-5.1, 5.1, "joint 2")
    joint_3_rad: float = bounded(-5.1, 5.1, "joint 3")
    joint_4_rad: float = bounded(-5.1, 5.1, "joint 4")
    joint_5_rad: float = bounded(-5.1, 5.1, "joint 5")
    joint_6_rad: float = bounded(-5.1, 5.1, "joint 6")
    joint_7_rad: float = bounded(-5.1, 5.1, "joint 7")

    def by_controller_joint(self) -> tuple[float, ...]:
        """The seven values in controller order 1..7."""
        return tuple(getattr(self, f"joint_{k}_rad") for k in CONTROLLER_JOINTS)


@dataclass(frozen=True)
class NominalPostureConfig:
    """The elbow posture IK prefers, and the home posture, of each arm."""

    left: JointPosture
    right: JointPosture


@dataclass(frozen=True)
class CartesianConfig:
    """TCP speed: the safety gate's limit for every motion, and straight-line (push) moves."""

    tcp_speed_limit_m_s: float = bounded(0.01, 1.5, "no TCP sample of any motion faster")
    line_speed_m_s: float = bounded(0.001, 1.5, "TCP speed of straight-line moves")
    line_acceleration_m_s2: float = bounded(0.01, 10.0, "TCP acceleration of line moves")
    line_jerk_m_s3: float = bounded(0.1, 1000.0, "TCP jerk of line moves")
    line_waypoint_spacing_m: float = bounded(0.0005, 0.05, "IK waypoints along a line")
    line_deviation_tolerance_m: float = bounded(1e-5, 0.01, "largest TCP deviation from a line")


@dataclass(frozen=True)
class CollisionConfig:
    """Arm-arm collision check on per-link capsules (app/robot/kinematics.py)."""

    min_arm_distance_m: float = bounded(0.0, 0.5, "closest the two arms' capsules may come")


@dataclass(frozen=True)
class IkConfig:
    """Damped least-squares IK (app/robot/kinematics.py)."""

    position_tolerance_m: float = bounded(1e-6, 0.01, "converged when the TCP is this close")
    orientation_tolerance_rad: float = bounded(1e-5, 0.1, "and turned at most this much")
    max_iterations: int = bounded(1, 10000, "iterations per attempt")
    restarts: int = bounded(0, 50, "attempts from seeded random postures after the nominal")
    restart_seed: int = bounded(0, 2**31 - 1, "seed of the restart postures' generator")
    damping: float = bounded(1e-6, 1.0, "damping of the least-squares step")
    orientation_weight_m: float = bounded(0.01, 10.0, "metres one radian of error counts as")
    nullspace_gain: float = bounded(0.0, 1.0, "pull towards the nominal posture per iteration")
    nullspace_tolerance_rad: float = bounded(
        1e-6, 0.1, "done when, within tolerance, the pull's step is below this"
    )
    max_step_rad: float = bounded(0.01, 1.0, "largest joint change per iteration")


@dataclass(frozen=True)
class SafetyConfig:
    """Safety gate settings not covered by the sections above."""

    start_tolerance_rad: float = bounded(
        0.0, 0.5, "a motion's first sample is at most this far from the arm's current joints"
    )


@dataclass(frozen=True)
class SkillsConfig:
    """Heights and steps of the skills (skills/), above the floors of :class:`FloorConfig`."""

    push_clearance_m: float = bounded(
        0.0, 0.01, "pushes and dilations run this far above the contact floor"
    )
    approach_clearance_m: float = bounded(
        0.0, 0.2, "the gripper approaches and leaves this far above the free-move floor"
    )
    ridge_waypoint_m: float = bounded(
        0.001, 0.05, "a ridge-following push is cut into straight lines about this long"
    )
    dilation_turn_rad: float = bounded(
        0.0, 3.2, "a dilation turns the wrist this far and back (0: no turn)"
    )
    grasp_clearance_m: float = bounded(
        0.0, 0.01, "a grasp goes at most this close to the contact floor"
    )
    lift_clearance_m: float = bounded(
        0.0, 0.2, "a grasped object is carried this far above its own height"
    )
    declutter_object_height_m: float = bounded(
        0.005, 0.2, "the image has no depth: every object is grasped as if this tall"
    )


@dataclass(frozen=True)
class RobotConfig:
    """The robot cell; load with :func:`load_robot_config`."""

    urdf_file: str = field(metadata={"doc": "URDF path; relative paths are from the YAML file"})
    control_period_s: float = bounded(0.001, 0.1, "trajectory sample period (EGM: 0.004)")
    table: TableConfig
    workspace: WorkspaceConfig
    floor: FloorConfig
    joint_limits: ArmJointLimits
    cartesian: CartesianConfig
    nominal_posture: NominalPostureConfig
    collision: CollisionConfig
    ik: IkConfig
    safety: SafetyConfig
    skills: SkillsConfig

    @property
    def free_floor_z_m(self) -> float:
        """Lowest TCP z (world frame) of a free move."""
        return self.table.surface_z_m + self.floor.free_move_clearance_m

    @property
    def contact_floor_z_m(self) -> float:
        """Lowest TCP z (world frame) of a contact move."""
        return self.table.surface_z_m + self.floor.push_height_m


def urdf_joint_limits(urdf: Path) -> dict[str, tuple[float, float, float]]:
    """``{joint name: (lower_rad, upper_rad, velocity_rad_s)}`` of the URDF's revolute joints."""
    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as exc:
        raise RobotConfigError(f"{urdf}: not a readable URDF ({exc})") from exc
    limits = {}
    for joint in root.iter("joint"):
        lim = joint.find("limit")
        if joint.get("type") == "revolute" and lim is not None:
            limits[joint.get("name", "")] = (
                float(lim.get("lower", "nan")),
                float(lim.get("upper", "nan")),
                float(lim.get("velocity", "nan")),
            )
    return limits


def check_footprint(corners: tuple[tuple[float, float], ...], key: str) -> None:
    """A footprint is at least three distinct corners going once round a convex polygon."""
    pts = np.asarray(corners, dtype=float)
    if len(pts) < 3:
        raise RobotConfigError(f"{key}: needs at least 3 corners, got {len(pts)}")
    edges = np.roll(pts, -1, axis=0) - pts
    if np.any(np.linalg.norm(edges, axis=1) < 1e-6):
        raise RobotConfigError(f"{key}: two neighbouring corners are the same point")
    following = np.roll(edges, -1, axis=0)
    turns = edges[:, 0] * following[:, 1] - edges[:, 1] * following[:, 0]
    area = _signed_area(pts)
    if abs(area) < 1e-6 or np.any(turns * np.sign(area) < -1e-12):
        raise RobotConfigError(f"{key}: the corners must go once round a convex polygon, in order")
    # a convex polygon's edges turn one way through one full turn; a star's go round twice
    headings = np.unwrap(np.arctan2(edges[:, 1], edges[:, 0]))
    if abs(headings[-1] - headings[0]) >= 2 * np.pi:
        raise RobotConfigError(f"{key}: the corners must go once round a convex polygon, in order")


def _check_consistency(cfg: RobotConfig, where: str) -> None:
    """Cross-key checks: a convex footprint, ordered ranges, floors inside the workspace,
    limits within the URDF's."""
    ws = cfg.workspace
    check_footprint(ws.footprint_xy_m, f"{where}: workspace.footprint_xy_m")
    if ws.z_min_m >= ws.z_max_m:
        raise RobotConfigError(
            f"{where}: workspace.z_min_m ({ws.z_min_m}) must be below z_max_m ({ws.z_max_m})"
        )
    if cfg.floor.push_height_m >= cfg.floor.free_move_clearance_m:
        raise RobotConfigError(
            f"{where}: floor.push_height_m ({cfg.floor.push_height_m}) must be below "
            f"free_move_clearance_m ({cfg.floor.free_move_clearance_m})"
        )
    if ws.z_min_m > cfg.contact_floor_z_m:
        raise RobotConfigError(
            f"{where}: workspace.z_min_m ({ws.z_min_m}) is above the contact floor "
            f"(table.surface_z_m + floor.push_height_m = {cfg.contact_floor_z_m:.4f})"
        )
    if ws.z_max_m <= cfg.free_floor_z_m:
        raise RobotConfigError(
            f"{where}: workspace.z_max_m ({ws.z_max_m}) must be above the free-move floor "
            f"({cfg.free_floor_z_m:.4f})"
        )
    if cfg.cartesian.line_speed_m_s > cfg.cartesian.tcp_speed_limit_m_s:
        raise RobotConfigError(
            f"{where}: cartesian.line_speed_m_s ({cfg.cartesian.line_speed_m_s}) exceeds "
            f"tcp_speed_limit_m_s ({cfg.cartesian.tcp_speed_limit_m_s})"
        )
    urdf = Path(cfg.urdf_file)
    if not urdf.is_file():
        raise RobotConfigError(f"{where}: urdf_file {urdf} not found")
    urdf_limits = urdf_joint_limits(urdf)
    motion = cfg.joint_limits.by_controller_joint()
    for arm, suffix in ARM_SUFFIXES.items():
        posture = getattr(cfg.nominal_posture, arm).by_controller_joint()
        for k, lim, value in zip(CONTROLLER_JOINTS, motion, posture, strict=True):
            name = f"yumi_joint_{k}_{suffix}"
            if name not in urdf_limits:
                raise RobotConfigError(f"{where}: the URDF {urdf} has no revolute joint {name}")
            lower, upper, vmax = urdf_limits[name]
            if lim.max_velocity_rad_s > vmax:
                raise RobotConfigError(
                    f"{where}: joint_limits.joint_{k}.max_velocity_rad_s "
                    f"({lim.max_velocity_rad_s}) exceeds the URDF's {vmax} rad/s for {name}"
                )
            if not lower <= value <= upper:
                raise RobotConfigError(
                    f"{where}: nominal_posture.{arm}.joint_{k}_rad ({value}) is outside "
                    f"{name}'s limits [{lower}, {upper}]"
                )


def load_robot_config(path: str | Path | None = None) -> RobotConfig:
    """The robot configuration at ``path`` (default: the shipped ``robot_config/robot.yaml``),
    fully validated. The URDF path is resolved against the YAML file's folder."""
    p = Path(path) if path is not None else DEFAULT_ROBOT_CONFIG
    data = read_yaml(p, RobotConfigError, "robot config")
    if data is None:
        raise RobotConfigError(f"{p}: expected a mapping, got an empty file")
    cfg = build_section(RobotConfig, data, str(p), RobotConfigError)
    urdf = Path(cfg.urdf_file)
    if not urdf.is_absolute():
        cfg = dataclasses.replace(cfg, urdf_file=str((p.parent / urdf).resolve()))
    _check_consistency(cfg, str(p))
    return cfg
