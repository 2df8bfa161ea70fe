"""YuMi kinematics on Pinocchio: the robot model, its current configuration, FK and IK.

:class:`YumiKinematics` holds the Pinocchio model and data built from ``robot_config/yumi.urdf``
and the configuration of the whole robot (both arms and both grippers). It gives each gripper's
tool centre point (TCP, the fingertips) by forward kinematics and solves IK for a TCP pose.

Conventions:

- Arms are ``"left"`` and ``"right"``. One arm's joints are a 7-vector in chain order
  (URDF order along the arm: joints 1, 2, 7, 3, 4, 5, 6). The controller (RAPID, RWS, EGM)
  numbers them 1..7; :func:`controller_to_chain` and :func:`chain_to_controller` convert.
- Positions are in the world frame (the URDF's ``world`` link): x forward, y to the robot's
  left, z up.
- "Gripper down with yaw psi" (:func:`gripper_down_rotation`) is the TCP frame with its z axis
  pointing straight down at the table and its x axis (the fingers' opening direction) at angle
  psi from world x, counter-clockwise seen from above. The gripper is symmetric, so psi and
  psi + pi grip alike; callers may try both.

IK is damped least squares on the arm's seven joints, position and orientation together, with
the joint limits enforced (each step is clipped to them, and joints pinned at a limit leave the
step), and a null-space pull towards the nominal posture of ``robot.yaml`` that chooses the
elbow. It starts from the current joints (warm start), then from the nominal posture, then
from postures drawn at random from a seed in ``robot.yaml`` (the far corners of the workspace
need postures far from the nominal one). It returns an :class:`IkResult` that says why a
target failed; only a malformed request (an unknown arm, a non-finite target) raises
:class:`KinematicsError`.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from app.errors import TraceError
from app.robot.robot_config import ARM_SUFFIXES, RobotConfig

log = logging.getLogger(__name__)

ARMS = ("left", "right")
#: Controller joint numbers of the seven arm joints, in chain order.
CHAIN_ORDER = (1, 2, 7, 3, 4, 5, 6)
_CHAIN_FROM_CONTROLLER = [k - 1 for k in CHAIN_ORDER]
_CONTROLLER_FROM_CHAIN = [CHAIN_ORDER.index(k) for k in range(1, 8)]

#: Finger travel of the grippers (per finger), metres.
FINGER_RANGE_M = (0.0, 0.025)

#: Arm-arm collision model: capsules on the segments between consecutive points of
#: :class:`ArmGeometry` (joints 2, 7, 3, 4, 5, 6 and the TCP), with the radii of
#: the URDF's cylinders on them (the last one covers the gripper's 70 x 50 mm housing).
#: Link 1 is left out: it turns about its own axis next to the body, where the two arms'
#: shoulders are always close together.
CAPSULE_RADII_M = np.array([0.045, 0.04, 0.04, 0.035, 0.035, 0.045])

#: Signs taking a right-arm posture (chain order) to its mirror image on the left arm: joints
#: 1, 7, 4 and 6 turn the other way, joints 2, 3 and 5 alike.
_MIRROR = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
_NULLSPACE_EPS = 1e-9


class KinematicsError(TraceError):
    """A request the robot model cannot take: an unknown arm or frame, a malformed vector."""


def controller_to_chain(values: Sequence[float] | np.ndarray) -> np.ndarray:
    """One arm's joint values in controller order (1..7) rearranged into chain order
    (1, 2, 7, 3, 4, 5, 6); works on the last axis of an array."""
    v = np.asarray(values, dtype=float)
    if v.shape[-1:] != (7,):
        raise KinematicsError(f"expected 7 joint values on the last axis, got shape {v.shape}")
    return v[..., _CHAIN_FROM_CONTROLLER]


def chain_to_controller(values: Sequence[float] | np.ndarray) -> np.ndarray:
    """The inverse of :func:`controller_to_chain`: chain order to controller order 1..7."""
    v = np.asarray(values, dtype=float)
    if v.shape[-1:] != (7,):
        raise KinematicsError(f"expected 7 joint values on the last axis, got shape {v.shape}")
    return v[..., _CONTROLLER_FROM_CHAIN]


def gripper_down_rotation(yaw_rad: float) -> np.ndarray:
    """TCP rotation (world from TCP) with the gripper pointing straight down at yaw ``yaw_rad``."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle, radians, of the rotation taking rotation matrix ``a`` to ``b``."""
    return float(np.linalg.norm(pin.log3(a.T @ b)))


def segment_distances(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Closest distances between segments [p1, q1] and [p2, q2] (points on the last axis,
    leading axes broadcast), by the clamped closed form for two segments."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.maximum(np.einsum("...i,...i", d1, d1), 1e-12)
    e = np.maximum(np.einsum("...i,...i", d2, d2), 1e-12)
    b = np.einsum("...i,...i", d1, d2)
    c = np.einsum("...i,...i", d1, r)
    f = np.einsum("...i,...i", d2, r)
    denom = a * e - b * b
    # closest point on line 1 to line 2, clamped to segment 1 (any s for parallel lines)
    s = np.where(
        denom > 1e-12 * a * e, np.clip((b * f - c * e) / np.maximum(denom, 1e-300), 0, 1), 0
    )
    t = (b * s + f) / e
    # t outside [0, 1]: clamp it and recompute s for that end of segment 2
    s = np.where(t < 0, np.clip(-c / a, 0, 1), np.where(t > 1, np.clip((b - c) / a, 0, 1), s))
    t = np.clip(t, 0, 1)
    gap = (p1 + d1 * s[..., None]) - (p2 + d2 * t[..., None])
    return np.linalg.norm(gap, axis=-1)


@dataclass(frozen=True, eq=False)
class TcpPose:
    """A TCP pose in the world frame: position (3,), metres; rotation (3, 3), world from TCP."""

    position: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True, eq=False)
class IkResult:
    """The outcome of an IK request. ``q`` (chain order, radians) is set on success only;
    ``reason`` says why it failed (empty on success); the errors are those of the best
    attempt."""

    arm: str
    q: np.ndarray | None
    reason: str
    position_error_m: float
    orientation_error_rad: float
    iterations: int

    @property
    def success(self) -> bool:
        return self.q is not None


@dataclass(frozen=True, eq=False)
class ArmGeometry:
    """FK of both arms over N samples: TCP positions (N, 3) and capsule points (N, 7, 3)."""

    tcp_left: np.ndarray
    tcp_right: np.ndarray
    points_left: np.ndarray
    points_right: np.ndarray

    def arm_distances(self) -> np.ndarray:
        """Per sample, the smallest surface distance between the two arms' capsules (N,)."""
        seg_l = (self.points_left[:, :-1, None, :], self.points_left[:, 1:, None, :])
        seg_r = (self.points_right[:, None, :-1, :], self.points_right[:, None, 1:, :])
        centre = segment_distances(seg_l[0], seg_l[1], seg_r[0], seg_r[1])
        surface = centre - CAPSULE_RADII_M[:, None] - CAPSULE_RADII_M[None, :]
        return surface.reshape(len(surface), -1).min(axis=1)


@dataclass(frozen=True, eq=False)
class _Arm:
    """Indices and fixed data of one arm in the Pinocchio model."""

    joint_names: tuple[str, ...]
    joint_ids: tuple[int, ...]
    iq: np.ndarray
    iv: np.ndarray
    finger_iq: tuple[int, int]
    tcp_frame: int
    lower: np.ndarray
    upper: np.ndarray
    nominal: np.ndarray
    shoulder: np.ndarray
    reach_m: float
    restarts: tuple[np.ndarray, ...]


class YumiKinematics:
    """The YuMi model (Pinocchio), its data and the current configuration of both arms and
    grippers. IK and FK read the current configuration (IK warm-starts from it) but never
    change it: the caller sets it when the robot has moved (:meth:`set_arm_joints`)."""

    def __init__(self, cfg: RobotConfig) -> None:
        self.cfg = cfg
        try:
            self.model = pin.buildModelFromUrdf(cfg.urdf_file)
        except (RuntimeError, ValueError, OSError) as exc:
            raise KinematicsError(f"{cfg.urdf_file}: Pinocchio cannot load it ({exc})") from exc
        self.data = self.model.createData()
        self._arms = {arm: self._index_arm(arm) for arm in ARMS}
        q = pin.neutral(self.model)
        for a in self._arms.values():
            q[a.iq] = a.nominal
        self._q = q

    # -- model lookup -------------------------------------------------------------------------

    def _frame(self, name: str) -> int:
        if not self.model.existFrame(name):
            frames = ", ".join(f.name for f in self.model.frames)
            raise KinematicsError(f"the robot model has no frame {name!r}; its frames: {frames}")
        return self.model.getFrameId(name)

    def _joint(self, name: str) -> int:
        if not self.model.existJointName(name):
            joints = ", ".join(self.model.names)
            raise KinematicsError(f"the robot model has no joint {name!r}; its joints: {joints}")
        return self.model.getJointId(name)

    def _index_arm(self, arm: str) -> _Arm:
        sfx = ARM_SUFFIXES[arm]
        names = tuple(f"yumi_joint_{k}_{sfx}" for k in CHAIN_ORDER)
        ids = tuple(self._joint(n) for n in names)
        for parent, child in itertools.pairwise(ids):
            if self.model.parents[child] != parent:
                raise KinematicsError(
                    f"{self.model.names[child]} does not follow {self.model.names[parent]} "
                    f"along the {arm} arm: the URDF's chain order is not 1, 2, 7, 3, 4, 5, 6"
                )
        iq = np.array([self.model.idx_qs[j] for j in ids])
        iv = np.array([self.model.idx_vs[j] for j in ids])
        fingers = tuple(
            self.model.idx_qs[self._joint(n)]
            for n in (f"gripper_{sfx}_joint", f"gripper_{sfx}_joint_m")
        )
        tcp = self._frame(f"gripper_{sfx}_tcp")
        nominal = controller_to_chain(getattr(self.cfg.nominal_posture, arm).by_controller_joint())
        # upper bound of the reach: the links' lengths from joint 1 to the TCP, straightened out
        links = [self.model.jointPlacements[j].translation for j in ids[1:]]
        links.append(self.model.frames[tcp].placement.translation)
        reach = float(sum(np.linalg.norm(v) for v in links))
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, pin.neutral(self.model))
        shoulder = data.oMi[ids[0]].translation.copy()
        lower = self.model.lowerPositionLimit[iq].copy()
        upper = self.model.upperPositionLimit[iq].copy()
        return _Arm(
            joint_names=names,
            joint_ids=ids,
            iq=iq,
            iv=iv,
            finger_iq=(int(fingers[0]), int(fingers[1])),
            tcp_frame=tcp,
            lower=lower,
            upper=upper,
            nominal=nominal,
            shoulder=shoulder,
            reach_m=reach,
            restarts=self._restart_postures(arm, nominal, lower, upper),
        )

    def _restart_postures(
        self, arm: str, nominal: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """The nominal posture, then ``ik.restarts`` postures drawn uniformly over the middle
        90% of the joint ranges from the generator seeded with ``ik.restart_seed``. The left
        arm gets the mirror images of the right arm's draws, so that the two arms solve
        mirrored targets alike."""
        rng = np.random.default_rng(self.cfg.ik.restart_seed)
        unit = rng.uniform(0.05, 0.95, size=(self.cfg.ik.restarts, 7))
        mirror = _MIRROR if arm == "left" else np.ones(7)
        lo = np.minimum(mirror * lower, mirror * upper)
        hi = np.maximum(mirror * lower, mirror * upper)
        draws = [np.clip(mirror * (lo + u * (hi - lo)), lower, upper) for u in unit]
        return (nominal, *draws)

    def _arm(self, arm: str) -> _Arm:
        try:
            return self._arms[arm]
        except (KeyError, TypeError):
            raise KinematicsError(
                f"unknown arm {arm!r}: the YuMi's arms are {', '.join(map(repr, ARMS))}"
            ) from None

    def _arm_vector(self, arm: str, q_arm: Sequence[float] | np.ndarray | None) -> np.ndarray:
        a = self._arm(arm)
        if q_arm is None:
            return self._q[a.iq].copy()
        q = np.asarray(q_arm, dtype=float)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise KinematicsError(f"{arm} arm: expected 7 finite joint values, got {q_arm!r}")
        return q.copy()

    # -- configuration ------------------------------------------------------------------------

    @property
    def q(self) -> np.ndarray:
        """A copy of the whole configuration (Pinocchio order, both arms and fingers)."""
        return self._q.copy()

    def joint_names(self, arm: str) -> tuple[str, ...]:
        """The arm's joint names in chain order."""
        return self._arm(arm).joint_names

    def arm_joints(self, arm: str) -> np.ndarray:
        """The arm's current joints, chain order, radians."""
        return self._q[self._arm(arm).iq].copy()

    def set_arm_joints(self, arm: str, q_arm: Sequence[float] | np.ndarray) -> None:
        """Record the arm's joints (chain order, radians), e.g. from the backend's state."""
        self._q[self._arm(arm).iq] = self._arm_vector(arm, q_arm)

    def gripper_opening(self, arm: str) -> float:
        """Opening of one finger of the arm's gripper, metres (0 closed, 0.025 fully open)."""
        return float(self._q[self._arm(arm).finger_iq[0]])

    def set_gripper_opening(self, arm: str, finger_m: float) -> None:
        """Record the gripper's finger opening; both fingers move alike (the URDF's mimic)."""
        a = self._arm(arm)
        if not FINGER_RANGE_M[0] <= finger_m <= FINGER_RANGE_M[1]:
            raise KinematicsError(
                f"{arm} gripper: finger opening {finger_m} m outside {FINGER_RANGE_M} m"
            )
        self._q[list(a.finger_iq)] = finger_m

    def joint_limits(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """The arm's URDF position limits (lower, upper), chain order, radians."""
        a = self._arm(arm)
        return a.lower.copy(), a.upper.copy()

    def nominal(self, arm: str) -> np.ndarray:
        """The arm's nominal posture (IK preference and home), chain order, radians."""
        return self._arm(arm).nominal.copy()

    def reach_m(self, arm: str) -> float:
        """An upper bound of the distance from the arm's shoulder (joint 1) to its TCP."""
        return self._arm(arm).reach_m

    def shoulder(self, arm: str) -> np.ndarray:
        """The position of the arm's joint 1 in the world frame."""
        return self._arm(arm).shoulder.copy()

    # -- forward kinematics -------------------------------------------------------------------

    def tcp_pose(self, arm: str, q_arm: Sequence[float] | np.ndarray | None = None) -> TcpPose:
        """The arm's TCP pose for joints ``q_arm`` (chain order; default: the current ones)."""
        a = self._arm(arm)
        q = self._q.copy()
        q[a.iq] = self._arm_vector(arm, q_arm)
        pin.forwardKinematics(self.model, self.data, q)
        m = pin.updateFramePlacement(self.model, self.data, a.tcp_frame)
        return TcpPose(position=m.translation.copy(), rotation=m.rotation.copy())

    def _points(self, a: _Arm) -> np.ndarray:
        """Capsule points (7, 3) of arm ``a`` from ``self.data`` (after forward kinematics):
        joints 2, 7, 3, 4, 5, 6 and the TCP, world frame."""
        pts = [self.data.oMi[j].translation for j in a.joint_ids[1:]]
        pts.append(pin.updateFramePlacement(self.model, self.data, a.tcp_frame).translation)
        return np.array(pts)

    def geometry(self, q_left: np.ndarray, q_right: np.ndarray) -> ArmGeometry:
        """FK of both arms over N samples of joints (N, 7) each, chain order."""
        ql, qr = np.atleast_2d(q_left), np.atleast_2d(q_right)
        if ql.shape != qr.shape or ql.shape[1:] != (7,):
            raise KinematicsError(f"expected two (N, 7) joint arrays, got {ql.shape}, {qr.shape}")
        left, right = self._arms["left"], self._arms["right"]
        q = self._q.copy()
        pts_l = np.empty((len(ql), 7, 3))
        pts_r = np.empty((len(qr), 7, 3))
        for i in range(len(ql)):
            q[left.iq] = ql[i]
            q[right.iq] = qr[i]
            pin.forwardKinematics(self.model, self.data, q)
            pts_l[i] = self._points(left)
            pts_r[i] = self._points(right)
        return ArmGeometry(
            tcp_left=pts_l[:, -1].copy(),
            tcp_right=pts_r[:, -1].copy(),
            points_left=pts_l,
            points_right=pts_r,
        )

    def tcp_positions(self, arm: str, q_samples: np.ndarray) -> np.ndarray:
        """TCP positions (N, 3) of the arm for N samples of its joints (N, 7)."""
        a = self._arm(arm)
        qs = np.atleast_2d(np.asarray(q_samples, dtype=float))
        if qs.shape[1:] != (7,):
            raise KinematicsError(f"{arm} arm: expected (N, 7) joint samples, got {qs.shape}")
        q = self._q.copy()
        out = np.empty((len(qs), 3))
        for i, qa in enumerate(qs):
            q[a.iq] = qa
            pin.forwardKinematics(self.model, self.data, q)
            out[i] = pin.updateFramePlacement(self.model, self.data, a.tcp_frame).translation
        return out

    # -- inverse kinematics -------------------------------------------------------------------

    def solve_ik(
        self,
        arm: str,
        position: Sequence[float] | np.ndarray,
        yaw_rad: float,
        q_start: Sequence[float] | np.ndarray | None = None,
        *,
        along_path: bool = False,
    ) -> IkResult:
        """Joints putting the arm's TCP at ``position`` with the gripper pointing down at yaw
        ``yaw_rad`` (see :func:`gripper_down_rotation`), starting from ``q_start`` (chain
        order; default: the arm's current joints).

        ``along_path=True`` is for a step along a path from a solved ``q_start``: the warm
        start only, ending as soon as the TCP is within tolerance, so that the solution stays
        next to ``q_start`` (no restarts elsewhere, no settling along the elbow's self-motion
        towards the nominal posture)."""
        if not np.isfinite(yaw_rad):
            raise KinematicsError(f"{arm} arm: yaw must be finite, got {yaw_rad!r}")
        return self.solve_pose_ik(
            arm, position, gripper_down_rotation(yaw_rad), q_start, along_path=along_path
        )

    def solve_pose_ik(
        self,
        arm: str,
        position: Sequence[float] | np.ndarray,
        rotation: np.ndarray,
        q_start: Sequence[float] | np.ndarray | None = None,
        *,
        along_path: bool = False,
    ) -> IkResult:
        """Joints putting the arm's TCP at ``position`` with ``rotation`` (world from TCP);
        ``q_start`` and ``along_path`` as for :meth:`solve_ik`."""
        a = self._arm(arm)
        p = np.asarray(position, dtype=float)
        r = np.asarray(rotation, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise KinematicsError(
                f"{arm} arm: target position must be 3 finite values, got {position!r}"
            )
        if (
            r.shape != (3, 3)
            or not np.allclose(r.T @ r, np.eye(3), atol=1e-6)
            or np.linalg.det(r) < 0
        ):
            raise KinematicsError(f"{arm} arm: target rotation must be a 3x3 rotation matrix")
        q0 = np.clip(self._arm_vector(arm, q_start), a.lower, a.upper)  # a start past a limit

        table_z = self.cfg.table.surface_z_m
        if p[2] < table_z:
            return self._failure(
                arm,
                f"target is {1000 * (table_z - p[2]):.0f} mm below the table top "
                f"(z {table_z:.3f} m)",
            )
        distance = float(np.linalg.norm(p - a.shoulder))
        if distance > a.reach_m:
            return self._failure(
                arm,
                f"target outside the reach of the {arm} arm: {distance:.3f} m from its "
                f"shoulder, reach {a.reach_m:.3f} m",
            )
        best: tuple[np.ndarray, float, float, int] | None = None
        total = 0
        for start in (q0,) if along_path else (q0, *a.restarts):
            q, pos_err, rot_err, iters, converged = self._attempt(
                a, p, r, start, settle=not along_path
            )
            total += iters
            if converged:
                return IkResult(arm, q, "", pos_err, rot_err, total)
            if best is None or self._cost(pos_err, rot_err) < self._cost(best[1], best[2]):
                best = (q, pos_err, rot_err, iters)
        assert best is not None
        reason = f"did not converge: {1000 * best[1]:.1f} mm, {np.degrees(best[2]):.1f} deg off"
        log.debug("%s arm IK for %s: %s", arm, np.round(p, 4), reason)
        return IkResult(arm, None, reason, best[1], best[2], total)

    def _cost(self, pos_err: float, rot_err: float) -> float:
        return pos_err + self.cfg.ik.orientation_weight_m * rot_err

    @staticmethod
    def _failure(arm: str, reason: str) -> IkResult:
        return IkResult(arm, None, reason, float("inf"), float("inf"), 0)

    def _attempt(
        self,
        a: _Arm,
        p_target: np.ndarray,
        r_target: np.ndarray,
        q_arm0: np.ndarray,
        *,
        settle: bool,
    ) -> tuple[np.ndarray, float, float, int, bool]:
        """One damped least-squares descent from ``q_arm0``: (q, position error, orientation
        error, iterations, converged). It ends when the TCP is within tolerance and, with
        ``settle``, the null-space pull has settled too (or, within tolerance, at the
        iteration limit)."""
        ik = self.cfg.ik
        model, data = self.model, self.data
        w = ik.orientation_weight_m
        damping = ik.damping**2 * np.eye(6)
        eye7 = np.eye(7)
        q = self._q.copy()
        qa = q_arm0.copy()
        pos_err = rot_err = float("inf")
        within: tuple[np.ndarray, float, float] | None = None
        for it in range(ik.max_iterations + 1):
            q[a.iq] = qa
            pin.computeJointJacobians(model, data, q)
            m = pin.updateFramePlacement(model, data, a.tcp_frame)
            e_pos = p_target - m.translation
            e_rot = m.rotation @ pin.log3(m.rotation.T @ r_target)
            pos_err, rot_err = float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))
            ok = pos_err <= ik.position_tolerance_m and rot_err <= ik.orientation_tolerance_rad
            if ok and not settle:
                return qa, pos_err, rot_err, it, True
            within = (qa, pos_err, rot_err) if ok else within
            if it == ik.max_iterations:
                break
            jac = pin.getFrameJacobian(model, data, a.tcp_frame, pin.LOCAL_WORLD_ALIGNED)[:, a.iv]
            jac[3:] *= w
            err = np.concatenate([e_pos, w * e_rot])
            posture = ik.nullspace_gain * (a.nominal - qa)
            free = np.ones(7)
            for _ in range(2):
                jf = jac * free
                jjt = jf @ jf.T
                null = eye7 - jf.T @ np.linalg.solve(jjt + _NULLSPACE_EPS * np.eye(6), jf)
                pull = free * (null @ posture)
                dq = jf.T @ np.linalg.solve(jjt + damping, err) + pull
                # a joint at a limit that the step pushes further out leaves the step
                pinned = (free > 0) & (((qa <= a.lower) & (dq < 0)) | ((qa >= a.upper) & (dq > 0)))
                if not pinned.any():
                    break
                free[pinned] = 0.0
            if ok and np.abs(pull).max() <= ik.nullspace_tolerance_rad:
                return qa, pos_err, rot_err, it, True
            largest = np.abs(dq).max()
            if largest > ik.max_step_rad:
                dq *= ik.max_step_rad / largest
            qa = np.clip(qa + dq, a.lower, a.upper)
        if within is not None:
            return within[0], within[1], within[2], ik.max_iterations, True
        return qa, pos_err, rot_err, ik.max_iterations, False
