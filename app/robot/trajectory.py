"""Time-parameterised arm motions: joint-space moves and straight TCP lines, with ruckig.

Both planners return a :class:`PlanResult`: a :class:`JointTrajectory` sampled at the
control period of ``robot.yaml`` (4 ms: EGM's 250 Hz), or the reason there is none.

- :func:`plan_joint_move`: ruckig's jerk-limited, time-synchronised profile from rest to rest
  between two joint vectors, within the per-joint velocity, acceleration and jerk limits of
  the config. Where the TCP would move faster than the Cartesian speed limit the whole profile
  is slowed down (limits scaled by k, k^2, k^3 stretch time by exactly 1/k).
- :func:`plan_line_move`: the TCP on a straight line at constant orientation (pushes). IK at
  waypoints along the line, at most ``line_waypoint_spacing_m`` apart, each warm-started from
  the previous one, gives the joint path q(s) over the TCP's arc length s, interpolated by a
  C2 cubic spline. ruckig then time-parameterises the single path coordinate s (rest to rest, within
  the line's speed, acceleration and jerk), with the limits lowered until every joint's
  velocity, acceleration and jerk along q(s(t)) is within its limits. Ruckig's
  ``intermediate_positions`` is not used (the PyPI build sends those to a cloud service).
  Each sample's TCP is checked by FK against the line: a deviation beyond
  ``line_deviation_tolerance_m`` refuses the move.

Joint vectors are one arm's seven joints in chain order (see :mod:`app.robot.kinematics`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory
from scipy.interpolate import CubicSpline

from app.robot.kinematics import KinematicsError, YumiKinematics, controller_to_chain
from app.robot.robot_config import RobotConfig

log = logging.getLogger(__name__)

#: Margin kept below a limit when a profile is slowed down to respect it.
_SLOWDOWN_MARGIN = 0.98
#: Attempts at slowing a profile down before giving up.
_MAX_SLOWDOWNS = 8
#: Largest joint change between neighbouring line waypoints; more means the IK switched
#: branch or crossed a singularity, and the line cannot be followed smoothly.
_MAX_WAYPOINT_STEP_RAD = 0.25
#: Below this a move has nothing to do: its trajectory is its one start sample.
_MIN_MOVE = 1e-9


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """One arm's motion, sampled every control period from t = 0 (rest) to the goal (rest).

    ``positions_rad``, ``velocities_rad_s``, ``accelerations_rad_s2`` are (N, 7), chain order;
    ``times_s`` is (N,). ``contact`` marks a contact move (a push), whose TCP may go down to
    the push height; a free move keeps above the free-move floor."""

    arm: str
    times_s: np.ndarray
    positions_rad: np.ndarray
    velocities_rad_s: np.ndarray
    accelerations_rad_s2: np.ndarray
    contact: bool

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])

    @property
    def n_samples(self) -> int:
        return len(self.times_s)

    @property
    def start(self) -> np.ndarray:
        return self.positions_rad[0].copy()

    @property
    def goal(self) -> np.ndarray:
        return self.positions_rad[-1].copy()


@dataclass(frozen=True, eq=False)
class BimanualMotion:
    """Both arms moving at once, from the same t = 0: ``left`` and ``right`` are each one
    arm's trajectory; the one that ends first rests at its goal until the other ends. The
    safety gate checks each against the other moving beside it
    (:func:`~app.robot.safety_gate.check_bimanual`)."""

    left: JointTrajectory
    right: JointTrajectory

    @property
    def duration_s(self) -> float:
        return max(self.left.duration_s, self.right.duration_s)

    @property
    def trajectories(self) -> tuple[JointTrajectory, JointTrajectory]:
        return self.left, self.right


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A planner's outcome: the trajectory, or ``None`` and the reason. ``line_deviation_m``
    is the largest TCP distance from the line, for line moves (``None`` for joint moves or
    when no trajectory was sampled)."""

    trajectory: JointTrajectory | None
    reason: str
    line_deviation_m: float | None = None

    @property
    def success(self) -> bool:
        return self.trajectory is not None


@dataclass(frozen=True)
class _Limits:
    """Velocity, acceleration, jerk limits of a set of coordinates."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    def scaled(self, k: float) -> _Limits:
        """The limits that run the same path 1/k times as long."""
        return _Limits(self.velocity * k, self.acceleration * k**2, self.jerk * k**3)


def joint_motion_limits(cfg: RobotConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The config's trajectory limits (velocity, acceleration, jerk), chain order."""
    lims = cfg.joint_limits.by_controller_joint()
    return (
        controller_to_chain([x.max_velocity_rad_s for x in lims]),
        controller_to_chain([x.max_acceleration_rad_s2 for x in lims]),
        controller_to_chain([x.max_jerk_rad_s3 for x in lims]),
    )


def _ruckig_profile(
    start: np.ndarray, goal: np.ndarray, limits: _Limits
) -> tuple[Trajectory | None, str]:
    """ruckig's time-optimal rest-to-rest profile between ``start`` and ``goal``."""
    dofs = len(start)
    inp = InputParameter(dofs)
    inp.current_position = start.tolist()
    inp.current_velocity = [0.0] * dofs
    inp.current_acceleration = [0.0] * dofs
    inp.target_position = goal.tolist()
    inp.target_velocity = [0.0] * dofs
    inp.target_acceleration = [0.0] * dofs
    inp.max_velocity = limits.velocity.tolist()
    inp.max_acceleration = limits.acceleration.tolist()
    inp.max_jerk = limits.jerk.tolist()
    profile = Trajectory(dofs)
    try:
        result = Ruckig(dofs).calculate(inp, profile)
    except RuckigError as exc:
        return None, f"ruckig refused the move: {str(exc).strip().splitlines()[0]}"
    if result not in (Result.Working, Result.Finished):
        return None, f"ruckig found no trajectory ({result.name})"
    return profile, ""


def _sample(profile: Trajectory, period_s: float) -> tuple[np.ndarray, ...]:
    """Times (N,) and positions, velocities, accelerations (N, dofs) every ``period_s``, the
    last sample at or just after the end (where the profile rests at its goal)."""
    duration = profile.duration
    n = max(1, math.ceil(duration / period_s - 1e-9)) + 1 if duration > 0 else 1
    times = np.arange(n) * period_s
    states = [profile.at_time(min(t, duration)) for t in times]
    pos = np.array([s[0] for s in states])
    vel = np.array([s[1] for s in states])
    acc = np.array([s[2] for s in states])
    return times, pos, vel, acc


def _check_arm_vector(kin: YumiKinematics, arm: str, q: np.ndarray, what: str) -> str:
    """Empty if ``q`` lies within the arm's joint limits, else the reason."""
    lower, upper = kin.joint_limits(arm)
    names = kin.joint_names(arm)
    for i in range(7):
        if not lower[i] <= q[i] <= upper[i]:
            return (
                f"{what} of {names[i]} is {q[i]:.4f} rad, outside its limits "
                f"[{lower[i]:.4f}, {upper[i]:.4f}]"
            )
    return ""


def _as_arm_vector(values: Sequence[float] | np.ndarray, arm: str, what: str) -> np.ndarray:
    q = np.asarray(values, dtype=float)
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise KinematicsError(f"{arm} arm: {what} must be 7 finite joint values, got {values!r}")
    return q


def plan_joint_move(
    kin: YumiKinematics,
    arm: str,
    goal: Sequence[float] | np.ndarray,
    cfg: RobotConfig,
    *,
    start: Sequence[float] | np.ndarray | None = None,
    contact: bool = False,
) -> PlanResult:
    """A jerk-limited joint-space move of ``arm`` from ``start`` (default: its current joints)
    to ``goal``, both chain order, within the config's joint and TCP speed limits."""
    q0 = kin.arm_joints(arm) if start is None else _as_arm_vector(start, arm, "start")
    q1 = _as_arm_vector(goal, arm, "goal")
    for q, what in ((q0, "start"), (q1, "goal")):
        reason = _check_arm_vector(kin, arm, q, what)
        if reason:
            return PlanResult(None, reason)
    limits = _Limits(*joint_motion_limits(cfg))
    speed_limit = cfg.cartesian.tcp_speed_limit_m_s
    period = cfg.control_period_s
    for _ in range(_MAX_SLOWDOWNS):
        profile, reason = _ruckig_profile(q0, q1, limits)
        if profile is None:
            return PlanResult(None, reason)
        times, pos, vel, acc = _sample(profile, period)
        pos[0], pos[-1] = q0, q1
        tcp = kin.tcp_positions(arm, pos)
        speed = _max_speed(tcp, period)
        if speed <= speed_limit * _SLOWDOWN_MARGIN:
            traj = JointTrajectory(arm, times, pos, vel, acc, contact)
            return PlanResult(traj, "")
        log.debug("joint move: TCP at %.3f m/s, slowing down", speed)
        limits = limits.scaled(_SLOWDOWN_MARGIN**2 * speed_limit / speed)
    return PlanResult(None, f"could not keep the TCP under {speed_limit} m/s")


def _max_speed(points: np.ndarray, period_s: float) -> float:
    if len(points) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).max() / period_s)


def plan_line_move(
    kin: YumiKinematics,
    arm: str,
    goal_position: Sequence[float] | np.ndarray,
    cfg: RobotConfig,
    *,
    start: Sequence[float] | np.ndarray | None = None,
    contact: bool = False,
) -> PlanResult:
    """The arm's TCP on a straight line from where it is at ``start`` (default: the current
    joints) to ``goal_position``, keeping its orientation, within the line's speed and the
    joint limits."""
    q0 = kin.arm_joints(arm) if start is None else _as_arm_vector(start, arm, "start")
    p1 = np.asarray(goal_position, dtype=float)
    if p1.shape != (3,) or not np.all(np.isfinite(p1)):
        raise KinematicsError(
            f"{arm} arm: line goal must be 3 finite values, got {goal_position!r}"
        )
    reason = _check_arm_vector(kin, arm, q0, "start")
    if reason:
        return PlanResult(None, reason)
    pose0 = kin.tcp_pose(arm, q0)
    p0 = pose0.position
    length = float(np.linalg.norm(p1 - p0))
    if length < _MIN_MOVE:
        zeros = np.zeros((1, 7))
        traj = JointTrajectory(arm, np.zeros(1), q0[None].copy(), zeros, zeros.copy(), contact)
        return PlanResult(traj, "", 0.0)

    # joint path: IK at waypoints along the line, each from the previous one
    cart = cfg.cartesian
    n = max(2, math.ceil(length / cart.line_waypoint_spacing_m))
    s_knots = np.linspace(0.0, length, n + 1)
    direction = (p1 - p0) / length
    waypoints = [q0]
    for s in s_knots[1:]:
        result = kin.solve_pose_ik(
            arm, p0 + s * direction, pose0.rotation, q_start=waypoints[-1], along_path=True
        )
        if not result.success:
            return PlanResult(
                None, f"no IK solution {1000 * s:.0f} mm along the line: {result.reason}"
            )
        assert result.q is not None
        step = float(np.abs(result.q - waypoints[-1]).max())
        if step > _MAX_WAYPOINT_STEP_RAD:
            return PlanResult(
                None,
                f"the joints jump {step:.2f} rad {1000 * s:.0f} mm along the line "
                "(a singularity or a change of arm posture)",
            )
        waypoints.append(result.q)
    # knots at where each waypoint's TCP really is along the line (IK leaves it up to its
    # tolerance off), so that ds is the TCP's arc length and the line speed holds
    along = (kin.tcp_positions(arm, np.array(waypoints)) - p0) @ direction
    along[0] = 0.0
    if np.any(np.diff(along) <= 0):
        return PlanResult(None, "the IK waypoints do not advance along the line")
    path = CubicSpline(along, np.array(waypoints), axis=0)

    traj_or_reason = _time_parameterise(path, float(along[-1]), cfg, arm, contact)
    if isinstance(traj_or_reason, str):
        return PlanResult(None, traj_or_reason)
    traj = traj_or_reason
    tcp = kin.tcp_positions(arm, traj.positions_rad)
    progress = np.clip((tcp - p0) @ direction, 0.0, length)
    deviation = np.linalg.norm(tcp - (p0 + progress[:, None] * direction), axis=1)
    worst = int(np.argmax(deviation))
    max_dev = float(deviation[worst])
    if max_dev > cart.line_deviation_tolerance_m:
        return PlanResult(
            None,
            f"the TCP leaves the line by {1000 * max_dev:.2f} mm at "
            f"t = {traj.times_s[worst]:.3f} s "
            f"(tolerance {1000 * cart.line_deviation_tolerance_m:.2f} mm)",
            max_dev,
        )
    return PlanResult(traj, "", max_dev)


def _time_parameterise(
    path: CubicSpline, length: float, cfg: RobotConfig, arm: str, contact: bool
) -> JointTrajectory | str:
    """Sample q(s(t)) with s(t) a ruckig profile over [0, length], slowed down until every
    joint keeps its velocity, acceleration and jerk limits; or the reason it cannot."""
    v_lim, a_lim, j_lim = joint_motion_limits(cfg)
    cart = cfg.cartesian
    period = cfg.control_period_s
    d1, d2 = path.derivative(1), path.derivative(2)
    dense = np.linspace(0.0, length, 8 * len(path.x))
    slope = np.abs(d1(dense)).max(axis=0) + 1e-12
    bend = np.abs(d2(dense)).max(axis=0) + 1e-12
    # first guess: half of each joint's acceleration for each of the two terms of q''(s(t))
    speed = min(
        cart.line_speed_m_s,
        float(np.min(v_lim / slope)),
        float(np.sqrt(np.min(0.5 * a_lim / bend))),
    )
    accel = min(cart.line_acceleration_m_s2, float(np.min(0.5 * a_lim / slope)))
    jerk = min(cart.line_jerk_m_s3, float(np.min(0.5 * j_lim / slope)))
    limits = _Limits(np.array([speed]), np.array([accel]), np.array([jerk]))
    for _ in range(_MAX_SLOWDOWNS):
        profile, reason = _ruckig_profile(np.zeros(1), np.array([length]), limits)
        if profile is None:
            return reason
        times, s, sd, sdd = (x.ravel() for x in _sample(profile, period))
        s = np.clip(s, 0.0, length)
        s[-1] = length
        pos = path(s)
        vel = d1(s) * sd[:, None]
        acc = d2(s) * sd[:, None] ** 2 + d1(s) * sdd[:, None]
        jerk_fd = np.abs(np.diff(acc, axis=0)) / period if len(acc) > 1 else np.zeros((1, 7))
        ratio_v = max(float((np.abs(vel) / v_lim).max()), 1e-12)
        ratio_a = max(float((np.abs(acc) / a_lim).max()), 1e-12)
        ratio_j = max(float((jerk_fd / j_lim).max()), 1e-12)
        if max(ratio_v, ratio_a, ratio_j) <= 1.0:
            pos[0] = path(0.0)
            return JointTrajectory(arm, times, pos, vel, acc, contact)
        k = _SLOWDOWN_MARGIN * min(1.0 / ratio_v, ratio_a**-0.5, ratio_j ** (-1.0 / 3.0), 1.0)
        log.debug(
            "line move: joint limits exceeded (v %.2f, a %.2f, j %.2f), x%.3f",
            ratio_v,
            ratio_a,
            ratio_j,
            k,
        )
        limits = limits.scaled(k)
    return "could not time the line within the joint limits"
