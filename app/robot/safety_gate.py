"""The safety gate: every motion passes :func:`check_motion` before any backend sees it.

The gate reads a :class:`~app.robot.trajectory.JointTrajectory` and the robot's current
state and either accepts the motion whole or refuses it whole, with one reason per failed
check, each naming the first offending sample (and its time). It never alters a motion.

Checks, on every sample:

- the samples themselves: finite, of the right shape, times increasing at most one control
  period apart, the first sample at the arm's current joints;
- joint position limits (the URDF's), joint velocity and acceleration limits (``robot.yaml``),
  both as sampled and as implied by neighbouring samples (so a jump between two samples cannot
  hide behind zero sampled velocities);
- the TCP inside the workspace (a convex footprint on the table between two heights), and
  above the floor: the free-move floor, or for a motion marked as a contact move the (lower)
  push height, never below it (except that a contact move whose arm was pressed below it may
  climb out, without going lower on the way);
- the TCP no faster than the Cartesian speed limit;
- the two arms' capsules (:data:`~app.robot.kinematics.CAPSULE_RADII_M`) at least the minimum
  distance apart, with the other arm where it is now, or moving along ``concurrent`` at the
  same time (a bimanual motion; :func:`check_bimanual` checks both of its arms so).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.robot.trajectory import BimanualMotion, JointTrajectory, joint_motion_limits

log = logging.getLogger(__name__)

#: Relative slack on limits, so that a profile that touches a limit exactly is not refused
#: for floating-point rounding.
_SLACK = 1e-6


@dataclass(frozen=True)
class SafetyVerdict:
    """The gate's answer: accepted when ``reasons`` is empty, else refused for those reasons."""

    reasons: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.reasons


def _at(i: int, times: np.ndarray) -> str:
    return f"first at sample {i} (t = {times[i]:.3f} s)"


def _first(mask: np.ndarray) -> int | None:
    """Index of the first True sample (along axis 0), or None."""
    hits = np.flatnonzero(mask.any(axis=1) if mask.ndim == 2 else mask)
    return int(hits[0]) if len(hits) else None


def _structure(traj: JointTrajectory, cfg: RobotConfig, what: str) -> list[str]:
    """Reasons the trajectory's arrays cannot be checked (or executed) at all."""
    if traj.arm not in ARMS:
        return [f"{what}: unknown arm {traj.arm!r} (the arms are {', '.join(ARMS)})"]
    n = len(np.atleast_1d(traj.times_s))
    shapes = {
        "times_s": (np.shape(traj.times_s), (n,)),
        "positions_rad": (np.shape(traj.positions_rad), (n, 7)),
        "velocities_rad_s": (np.shape(traj.velocities_rad_s), (n, 7)),
        "accelerations_rad_s2": (np.shape(traj.accelerations_rad_s2), (n, 7)),
    }
    for name, (shape, expected) in shapes.items():
        if shape != expected:
            return [f"{what}: malformed, {name} has shape {shape}, expected {expected}"]
    if n == 0:
        return [f"{what}: malformed, no samples"]
    for name in shapes:
        if not np.all(np.isfinite(getattr(traj, name))):
            return [f"{what}: malformed, {name} holds non-finite values"]
    steps = np.diff(traj.times_s)
    bad = np.flatnonzero((steps <= 0) | (steps > cfg.control_period_s * (1 + _SLACK)))
    if len(bad):
        i = int(bad[0]) + 1
        return [
            f"{what}: sample times must increase by at most the control period "
            f"({cfg.control_period_s} s); {_at(i, traj.times_s)}"
        ]
    return []


def _joint_checks(traj: JointTrajectory, kin: YumiKinematics, cfg: RobotConfig) -> list[str]:
    """Start, joint position, velocity and acceleration limits."""
    reasons: list[str] = []
    names = kin.joint_names(traj.arm)
    times, q = traj.times_s, traj.positions_rad

    offset = float(np.abs(q[0] - kin.arm_joints(traj.arm)).max())
    if offset > cfg.safety.start_tolerance_rad:
        reasons.append(
            f"start: the motion starts {offset:.3f} rad from the {traj.arm} arm's current "
            f"joints (tolerance {cfg.safety.start_tolerance_rad} rad)"
        )

    lower, upper = kin.joint_limits(traj.arm)
    span = upper - lower
    outside = (q < lower - _SLACK * span) | (q > upper + _SLACK * span)
    i = _first(outside)
    if i is not None:
        j = int(np.flatnonzero(outside[i])[0])
        reasons.append(
            f"joint limit: {names[j]} at {q[i, j]:.4f} rad, outside "
            f"[{lower[j]:.4f}, {upper[j]:.4f}], {_at(i, times)}"
        )

    v_lim, a_lim, _ = joint_motion_limits(cfg)
    dt = np.diff(times)[:, None]
    for label, sampled, implied, limit, unit in (
        ("joint velocity", traj.velocities_rad_s, np.diff(q, axis=0) / dt, v_lim, "rad/s"),
        (
            "joint acceleration",
            traj.accelerations_rad_s2,
            np.diff(traj.velocities_rad_s, axis=0) / dt,
            a_lim,
            "rad/s^2",
        ),
    ):
        # implied[k] is the mean rate over samples k..k+1: report it at sample k+1
        rate = np.abs(sampled)
        rate[1:] = np.maximum(rate[1:], np.abs(implied))
        over = rate > limit * (1 + _SLACK)
        i = _first(over)
        if i is not None:
            j = int(np.flatnonzero(over[i])[0])
            reasons.append(
                f"{label}: {names[j]} at {rate[i, j]:.3f} {unit}, above its limit "
                f"{limit[j]:.3f} {unit}, {_at(i, times)}"
            )
    return reasons


def _other_arm_positions(
    times: np.ndarray, other: str, kin: YumiKinematics, concurrent: JointTrajectory | None
) -> np.ndarray:
    """The other arm's joints (N, 7) at ``times``: where it is now, or along ``concurrent``
    (linearly between its samples, at rest at its ends)."""
    if concurrent is None:
        return np.repeat(kin.arm_joints(other)[None], len(times), axis=0)
    return np.stack(
        [np.interp(times, concurrent.times_s, concurrent.positions_rad[:, j]) for j in range(7)],
        axis=1,
    )


def _tcp_checks(traj: JointTrajectory, tcp: np.ndarray, cfg: RobotConfig) -> list[str]:
    """Workspace box, floor and Cartesian speed of the TCP samples (N, 3)."""
    reasons: list[str] = []
    times = traj.times_s
    ws = cfg.workspace
    i = _first(~ws.holds(tcp))
    if i is not None:
        x, y, z = tcp[i]
        reasons.append(
            f"workspace: TCP at ({x:.3f}, {y:.3f}, {z:.3f}) m, outside the workspace "
            f"({ws.footprint_text()}, z [{ws.z_min_m}, {ws.z_max_m}] m), {_at(i, times)}"
        )

    if traj.contact:
        floor, label = (
            cfg.contact_floor_z_m,
            f"the push height (table + {cfg.floor.push_height_m} m)",
        )
    else:
        floor = cfg.free_floor_z_m
        label = f"the free-move floor (table + {cfg.floor.free_move_clearance_m} m)"
    below = tcp[:, 2] < floor
    if traj.contact and below[0] and not below.all():
        # The arm was pressed below the push height (by the cables, in contact): a contact
        # move may still climb out, never going lower on the way.
        k = int(np.argmin(below))
        if np.all(np.diff(tcp[: k + 1, 2]) >= -1e-7):
            below[:k] = False
    i = _first(below)
    if i is not None:
        reasons.append(
            f"floor: TCP at z {tcp[i, 2]:.4f} m, {1000 * (floor - tcp[i, 2]):.2f} mm below "
            f"{label} at z {floor:.4f} m, {_at(i, times)}"
        )

    if len(tcp) > 1:
        speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / np.diff(times)
        limit = cfg.cartesian.tcp_speed_limit_m_s
        over = np.flatnonzero(speed > limit * (1 + _SLACK))
        if len(over):
            i = int(over[0]) + 1
            reasons.append(
                f"TCP speed: {speed[i - 1]:.3f} m/s, above the limit {limit} m/s, {_at(i, times)}"
            )
    return reasons


def check_motion(
    trajectory: JointTrajectory,
    kin: YumiKinematics,
    cfg: RobotConfig,
    *,
    concurrent: JointTrajectory | None = None,
) -> SafetyVerdict:
    """Accept or refuse ``trajectory`` whole (see the module docstring). ``kin`` gives the
    current state of both arms; ``concurrent``, if given, is the other arm's motion run at the
    same time, from the same t = 0."""
    reasons = _structure(trajectory, cfg, "motion")
    if concurrent is not None:
        reasons += _structure(concurrent, cfg, "concurrent motion")
        if not reasons and concurrent.arm == trajectory.arm:
            reasons.append(f"concurrent motion: it moves the same arm ({trajectory.arm})")
    if reasons:
        return _refuse(trajectory, reasons)

    reasons = _joint_checks(trajectory, kin, cfg)
    arm = trajectory.arm
    other = "left" if arm == "right" else "right"
    times = trajectory.times_s
    if concurrent is not None and concurrent.duration_s > trajectory.duration_s:
        # the moving arm rests at its goal while the other one finishes
        extra = concurrent.times_s[concurrent.times_s > trajectory.duration_s]
        times = np.concatenate([times, extra])
    n = trajectory.n_samples
    q_arm = np.concatenate(
        [trajectory.positions_rad, np.repeat(trajectory.positions_rad[-1:], len(times) - n, 0)]
    )
    q_other = _other_arm_positions(times, other, kin, concurrent)
    pair = (q_arm, q_other) if arm == "left" else (q_other, q_arm)
    geometry = kin.geometry(*pair)
    tcp = (geometry.tcp_left if arm == "left" else geometry.tcp_right)[:n]
    reasons += _tcp_checks(trajectory, tcp, cfg)

    gap = geometry.arm_distances()
    close = np.flatnonzero(gap < cfg.collision.min_arm_distance_m)
    if len(close):
        i = int(close[0])
        reasons.append(
            f"arm collision: the arms come within {gap[i]:.3f} m of each other (minimum "
            f"{cfg.collision.min_arm_distance_m} m), first at t = {times[i]:.3f} s"
        )
    if reasons:
        return _refuse(trajectory, reasons)
    return SafetyVerdict(())


def check_bimanual(motion: BimanualMotion, kin: YumiKinematics, cfg: RobotConfig) -> SafetyVerdict:
    """Accept or refuse both arms' motion whole: each arm's trajectory must be that arm's and
    pass :func:`check_motion` with the other one moving beside it."""
    reasons: list[str] = []
    for arm, traj in (("left", motion.left), ("right", motion.right)):
        if traj.arm != arm:
            reasons.append(f"bimanual motion: its {arm} trajectory moves the {traj.arm!r} arm")
    if reasons:
        return SafetyVerdict(tuple(reasons))
    for traj, beside in ((motion.left, motion.right), (motion.right, motion.left)):
        verdict = check_motion(traj, kin, cfg, concurrent=beside)
        reasons += [f"{traj.arm} arm: {why}" for why in verdict.reasons]
    return SafetyVerdict(tuple(reasons))


def _refuse(trajectory: JointTrajectory, reasons: list[str]) -> SafetyVerdict:
    log.debug("safety gate refused a %s-arm motion: %s", trajectory.arm, "; ".join(reasons))
    return SafetyVerdict(tuple(reasons))
