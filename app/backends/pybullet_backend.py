"""The simulated cell as a robot backend: the YuMi of a :class:`~app.sim.world.SimWorld`.

:class:`PybulletBackend` drives the robot loaded into a world (``SimWorld.add_robot``) with
pybullet's position motors, so the arms push cables and carry objects through contacts:

- A motion (:meth:`PybulletBackend.start_motion`) is followed sample by sample: before every
  physics step the arm's seven motors get the trajectory's position and velocity at the end of
  that step, interpolated linearly between its samples (trajectories are sampled at the
  control period, the physics runs at ``cell.yaml``'s time step; the two need not match).
  Trajectories are in chain order (joints 1, 2, 7, 3, 4, 5, 6, as the kinematics); the motors
  are found by joint name, so the URDF's order in pybullet does not matter.
- The motion ends SUCCESS once the trajectory's time is over and every joint is within
  ``goal_tolerance_rad`` of the goal (kept below the safety gate's start tolerance, so that the
  next motion, planned from this goal, passes the gate). It ends EXECUTION_FAILURE when a joint
  lags its target by more than ``lag_limit_rad`` (the arm is blocked) or has not reached the
  goal ``settle_limit_s`` after the end; the arm then holds where it is.
- A bimanual motion (:meth:`PybulletBackend.start_bimanual`) drives both arms so in the same
  physics steps; it ends SUCCESS when both are at their goals and EXECUTION_FAILURE as soon as
  either fails, both arms then holding where they are.
- Free space: once no cable link or object has moved more than ``cell.yaml``'s
  ``simulation.rest_motion_m`` over ``rest_window_s`` of physics steps taken with the robot
  clear of everything, and for as long as no moving robot link's box comes within
  ``free_space_clearance_m`` of another body's and no gripper holds anything, steps pass
  without physics: a moving arm is set to its trajectory's target, the rest stays where it
  rests, and the clock goes on (:attr:`PybulletBackend.skipped_s` adds the time up). A
  physics step would have left the resting cables as they are; this one costs nothing. The
  grippers open and close so too, at the finger speed. A foreground object held between a
  gripper's fingers counts as the robot's: its box keeps the same clearance, and it moves
  with the fingers (as the grip's friction carries it), so a carry high above the cables
  passes so too. Near anything, and with a gripper closed on anything else, every step is
  simulated; anything added to the world (a dropped object) or let go needs the rest check
  again.
- :meth:`PybulletBackend.cancel` holds the measured pose. Nothing moves but in
  :meth:`PybulletBackend.step` (and in the blocking :meth:`PybulletBackend.set_gripper`),
  which advances the physics on the world's clock (:meth:`PybulletBackend.now_s`).
- Grippers: pybullet ignores the URDF's ``<mimic>``, so both finger joints get the same target;
  the fingers move no faster than the real gripper's 25 mm/s.
  A gripper command ends SUCCESS when the fingers reach the opening or stall (on an object they
  grasp); it is refused while an arm moves.
- :meth:`PybulletBackend.capture_image` parks the arms for the picture itself: it resets both
  arms' joints to ``cell.yaml``'s parked posture (out of the camera's view), renders with
  :func:`app.sim.scene_render.render` and resets the joints (positions and velocities) back,
  without a physics step in between, so that the world's dynamics never see the parked arms.
  Callers need not move the arms out of view first, and the skills' home posture stays in
  the workspace where the gate wants it. pybullet's part of the picture (all but the cables)
  is kept from one capture to the next while nothing it draws has moved
  (:class:`app.sim.scene_render.SceneLayerCache`).

The factory builds it as ``make_backend("pybullet", kin=..., cfg=..., world=..., camera=...)``;
:mod:`app.backends.sim_bench` measures its speed.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from app.backends.backend import (
    BackendError,
    ExecutionStatus,
    MotionOutcome,
    MotionStatus,
    RobotBackend,
    start_refusal,
)
from app.backends.factory import register_backend
from app.robot.kinematics import (
    ARMS,
    CHAIN_ORDER,
    FINGER_RANGE_M,
    YumiKinematics,
    controller_to_chain,
)
from app.robot.robot_config import ARM_SUFFIXES, RobotConfig
from app.robot.trajectory import BimanualMotion, JointTrajectory
from app.sim.camera import Camera
from app.sim.pybullet_quiet import p
from app.sim.scene_render import SceneLayerCache, render
from app.sim.world import SimWorld

log = logging.getLogger(__name__)

#: Fingers that moved less than this over :data:`_STALL_WINDOW_S` have stopped (on an object):
#: about a seventh of their free travel in that time (25 mm/s x 60 ms = 1.5 mm). Squeezing a
#: light object that rests on cables, they still creep by more than 50 um per window.
_STALL_MOVE_M = 2e-4
_STALL_WINDOW_S = 0.06
#: Closing speed the fingers' motors aim at while they hold an object (they stand still
#: against it: the speed only makes the motors push with their whole force).
_GRIP_CLOSING_SPEED_M_S = 0.5


class _RestWindow(NamedTuple):
    """The rest check's current window of physics steps."""

    revision: int  # the world's revision after the window's latest step
    positions: np.ndarray  # the movable bodies' centres at its start
    steps: int  # its steps so far
    carried: tuple[int, ...]  # the held objects it leaves out


class PybulletBackend(RobotBackend):
    """The robot of ``world`` (loaded with :meth:`SimWorld.add_robot`), seen by ``camera``.

    ``joints`` (chain order, per arm) resets the arms there at the start (a teleport, before
    any step); by default they stay where the world has them (parked). ``render_seed`` seeds
    the sensor noise (and table texture, with ``textured``) of the captured images.
    ``arm_gain`` and ``finger_gain`` are the motors' position gains (pybullet's constraint
    motors, between 0 and 1); forces are limited to the URDF's joint efforts. The fingers move
    at most ``finger_speed_m_s`` (the YuMi gripper's 25 mm/s): at pybullet's speed limit
    they would cross a 4 mm cable within one time step and pass through it.
    """

    def __init__(
        self,
        world: SimWorld,
        camera: Camera,
        *,
        joints: Mapping[str, np.ndarray] | None = None,
        goal_tolerance_rad: float = 0.004,
        lag_limit_rad: float = 0.1,
        settle_limit_s: float = 0.5,
        gripper_tolerance_m: float = 5e-4,
        gripper_timeout_s: float = 2.0,
        finger_speed_m_s: float = 0.025,
        arm_gain: float = 0.3,
        finger_gain: float = 0.3,
        grip_force_n: float = 15.0,
        render_seed: int = 0,
        textured: bool = False,
    ) -> None:
        if world.robot is None:
            raise BackendError(
                "pybullet backend: the world has no robot; load it with SimWorld.add_robot() "
                "(or make_sim_scene(..., robot=True))"
            )
        self.world = world
        self.camera = camera
        self.goal_tolerance_rad = goal_tolerance_rad
        self.lag_limit_rad = lag_limit_rad
        self.settle_limit_s = settle_limit_s
        self.gripper_tolerance_m = gripper_tolerance_m
        self.gripper_timeout_s = gripper_timeout_s
        self.finger_speed_m_s = finger_speed_m_s
        self.arm_gain = arm_gain
        self.finger_gain = finger_gain
        self.grip_force_n = grip_force_n
        self.textured = textured
        self._rng = np.random.default_rng(render_seed)
        #: pybullet's part of the pictures, kept while nothing it draws moves
        self._layers = SceneLayerCache()
        self._body = world.robot
        self._client = world.client
        self._dt = world.cell.simulation.timestep_s
        names = self._joint_indices()
        self._arm_idx: dict[str, list[int]] = {}
        self._finger_idx: dict[str, list[int]] = {}
        for arm in ARMS:
            sfx = ARM_SUFFIXES[arm]
            wanted = [f"yumi_joint_{k}_{sfx}" for k in CHAIN_ORDER]
            fingers = [f"gripper_{sfx}_joint", f"gripper_{sfx}_joint_m"]
            missing = [n for n in (*wanted, *fingers) if n not in names]
            if missing:
                raise BackendError(f"pybullet backend: the robot has no joint {missing[0]}")
            self._arm_idx[arm] = [names[n] for n in wanted]
            self._finger_idx[arm] = [names[n] for n in fingers]
        # the link the fingers slide on (their joints' parent): a held object moves with it
        self._hand_link = {arm: self._parent_link(self._finger_idx[arm][0]) for arm in ARMS}
        self._arm_force = {arm: [self._max_force(j) for j in self._arm_idx[arm]] for arm in ARMS}
        self._finger_force = [self._max_force(j) for j in self._finger_idx["left"]]
        rob = world.cell.robot
        self._park = {
            "right": controller_to_chain(rob.park_right_rad),
            "left": controller_to_chain(rob.park_left_rad),
        }
        sim = world.cell.simulation
        #: cell.yaml's ``simulation.free_space_clearance_m`` (0: physics in every step)
        self.free_space_clearance_m = sim.free_space_clearance_m
        self._rest_motion_m = sim.rest_motion_m
        self._rest_window_steps = max(1, round(sim.rest_window_s / self._dt))
        # the rest check's window, and the world revision at which it last found rest
        self._rest_window: _RestWindow | None = None
        self._rest_revision = -1
        self._gripping: set[str] = set()
        # the foreground object each gripping arm holds between its fingers (none for a grip
        # on anything else: a cable, nothing)
        self._held: dict[str, int] = {}
        #: simulated seconds that passed without physics (:meth:`_free_space`), for benchmarks
        self.skipped_s = 0.0
        self._active: tuple[JointTrajectory, ...] | None = None
        self._started_at = 0.0
        self._outcome: MotionOutcome | None = None
        self._pending_s = 0.0
        self._closed = False
        if joints is not None:
            self.reset_joints(joints)
        for arm in ARMS:
            self._hold_arm(arm, self._measured(arm))
            opening = self._finger_positions(arm).mean()
            self._drive_fingers(arm, float(np.clip(opening, *FINGER_RANGE_M)))

    # -- pybullet access ---------------------------------------------------------------------

    def _joint_indices(self) -> dict[str, int]:
        c, body = self._client, self._body
        return {
            p.getJointInfo(body, j, physicsClientId=c)[1].decode(): j
            for j in range(p.getNumJoints(body, physicsClientId=c))
        }

    def _max_force(self, joint: int) -> float:
        return float(p.getJointInfo(self._body, joint, physicsClientId=self._client)[10])

    def _parent_link(self, joint: int) -> int:
        return int(p.getJointInfo(self._body, joint, physicsClientId=self._client)[16])

    def _states(self, indices: list[int]) -> tuple[np.ndarray, np.ndarray]:
        states = p.getJointStates(self._body, indices, physicsClientId=self._client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def _measured(self, arm: str) -> np.ndarray:
        return self._states(self._arm_idx[arm])[0]

    def _finger_positions(self, arm: str) -> np.ndarray:
        return self._states(self._finger_idx[arm])[0]

    def _drive_arm(self, arm: str, q: np.ndarray, qd: np.ndarray) -> None:
        p.setJointMotorControlArray(
            self._body,
            self._arm_idx[arm],
            p.POSITION_CONTROL,
            targetPositions=q.tolist(),
            targetVelocities=qd.tolist(),
            forces=self._arm_force[arm],
            positionGains=[self.arm_gain] * 7,
            velocityGains=[1.0] * 7,
            physicsClientId=self._client,
        )

    def _hold_arm(self, arm: str, q: np.ndarray) -> None:
        self._drive_arm(arm, q, np.zeros(7))

    def _drive_fingers(self, arm: str, opening_m: float) -> None:
        self._gripping.discard(arm)
        if self._held.pop(arm, None) is not None:
            self._rest_revision = -1  # what it lets go of falls and settles under physics
        for j, force in zip(self._finger_idx[arm], self._finger_force, strict=True):
            p.setJointMotorControl2(
                self._body,
                j,
                p.POSITION_CONTROL,
                targetPosition=opening_m,
                targetVelocity=0.0,
                force=force,
                positionGain=self.finger_gain,
                velocityGain=1.0,
                maxVelocity=self.finger_speed_m_s,
                physicsClientId=self._client,
            )

    def _grip(self, arm: str) -> None:
        """Hold what the closing fingers stopped on with ``grip_force_n`` per finger (the
        gripper's force control): a velocity motor closing fast, capped at that force, so
        that the solver pushes with the whole force (a position motor limited to the finger
        speed gets only as much as its few iterations build up, a couple of newtons)."""
        self._gripping.add(arm)
        for j in self._finger_idx[arm]:
            p.setJointMotorControl2(
                self._body,
                j,
                p.VELOCITY_CONTROL,
                targetVelocity=-_GRIP_CLOSING_SPEED_M_S,
                force=self.grip_force_n,
                physicsClientId=self._client,
            )
        held = self._object_between_fingers(arm)
        if held is not None:
            self._held[arm] = held

    def _object_between_fingers(self, arm: str) -> int | None:
        """The one foreground object both of ``arm``'s fingers touch, or None."""
        objects = {o.body for o in self.world.objects}
        touched = [
            {
                c[2]
                for c in p.getContactPoints(
                    bodyA=self._body, linkIndexA=j, physicsClientId=self._client
                )
            }
            for j in self._finger_idx[arm]
        ]
        both = touched[0] & touched[1] & objects
        return next(iter(both)) if len(both) == 1 else None

    def _hand_state(self, arm: str) -> tuple:
        """pybullet's state of ``arm``'s hand link, from the joints as they are now: [4] and
        [5] its frame's world position and orientation, [6] and [7] its linear and angular
        velocity."""
        return p.getLinkState(
            self._body,
            self._hand_link[arm],
            computeLinkVelocity=True,
            computeForwardKinematics=True,
            physicsClientId=self._client,
        )

    def _held_in_hand(self) -> dict[int, tuple[str, tuple, tuple]]:
        """Each held object's pose in its hand's frame: {body: (arm, position, orientation)}."""
        out = {}
        for arm, body in self._held.items():
            hand = self._hand_state(arm)
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self._client)
            out[body] = (arm, *p.multiplyTransforms(*p.invertTransform(hand[4], hand[5]), pos, orn))
        return out

    def _carry(self, in_hand: Mapping[int, tuple[str, tuple, tuple]]) -> None:
        """Put each held object where its hand has moved it (poses from :meth:`_held_in_hand`,
        taken before the hand moved), with the hand's velocity at that point: in free space a
        held object moves with the fingers that hold it, as the grip's friction would carry it."""
        c = self._client
        for body, (arm, rel_pos, rel_orn) in in_hand.items():
            state = self._hand_state(arm)
            pos, orn = p.multiplyTransforms(state[4], state[5], rel_pos, rel_orn)
            arm_r = np.subtract(pos, state[4])
            linear = np.asarray(state[6]) + np.cross(state[7], arm_r)
            p.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=c)
            p.resetBaseVelocity(body, linear.tolist(), list(state[7]), physicsClientId=c)

    def _check_open(self) -> None:
        if self._closed:
            raise BackendError("pybullet backend: used after close()")

    # -- simulation-only set-up ---------------------------------------------------------------

    def reset_joints(self, joints: Mapping[str, np.ndarray]) -> None:
        """Teleport the arms in ``joints`` (chain order) there at rest and hold them; for setting
        a scene up (the simulator only: the real robot has nothing like it).

        Raises:
            BackendError: a motion is running, or a joint vector is not 7 finite values.
        """
        self._check_open()
        if self._active is not None:
            raise BackendError("pybullet backend: cannot reset the joints while a motion runs")
        for arm, q in joints.items():
            if arm not in ARMS:
                raise BackendError(f"pybullet backend: unknown arm {arm!r}")
            values = np.asarray(q, dtype=float)
            if values.shape != (7,) or not np.all(np.isfinite(values)):
                raise BackendError(f"pybullet backend: {arm} arm needs 7 finite joints, got {q}")
            for j, v in zip(self._arm_idx[arm], values, strict=True):
                p.resetJointState(self._body, j, float(v), 0.0, physicsClientId=self._client)
            self._hold_arm(arm, values)

    # -- RobotBackend -------------------------------------------------------------------------

    supports_bimanual = True

    def start_motion(self, trajectory: JointTrajectory) -> MotionOutcome:
        self._check_open()
        if (refusal := start_refusal(trajectory, busy=self._active is not None)) is not None:
            return refusal
        log.debug(
            "pybullet backend: %s-arm motion of %.3f s", trajectory.arm, trajectory.duration_s
        )
        return self._begin((trajectory,))

    def start_bimanual(self, motion: BimanualMotion) -> MotionOutcome:
        self._check_open()
        if (refusal := start_refusal(motion, busy=self._active is not None)) is not None:
            return refusal
        log.debug("pybullet backend: bimanual motion of %.3f s", motion.duration_s)
        return self._begin(motion.trajectories)

    def _begin(self, trajectories: tuple[JointTrajectory, ...]) -> MotionOutcome:
        for traj in trajectories:
            if traj.positions_rad.ndim != 2 or traj.positions_rad.shape[1] != 7:
                return MotionOutcome(
                    ExecutionStatus.PRECONDITION_FAILURE,
                    f"a trajectory needs (N, 7) positions, got {traj.positions_rad.shape}",
                )
        self._active = trajectories
        self._started_at = self.now_s()
        self._outcome = None
        return MotionOutcome.success()

    def _target(self, traj: JointTrajectory, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The trajectory's position and velocity at ``t`` after its start (its goal at rest
        past its end)."""
        if t >= traj.duration_s:
            return traj.goal, np.zeros(7)
        times = traj.times_s
        if len(times) < 2:
            return traj.goal, np.zeros(7)
        # linear between the two samples around t, all joints at once (as np.interp would)
        k = min(max(int(np.searchsorted(times, t, side="right")) - 1, 0), len(times) - 2)
        span = times[k + 1] - times[k]
        a = min(max((t - times[k]) / span, 0.0), 1.0) if span > 0 else 1.0
        pos, vel = traj.positions_rad, traj.velocities_rad_s
        return pos[k] + a * (pos[k + 1] - pos[k]), vel[k] + a * (vel[k + 1] - vel[k])

    def _finish(self, outcome: MotionOutcome) -> None:
        if not outcome.ok:
            log.warning("pybullet backend: %s", outcome.message)
        self._active = None
        self._outcome = outcome

    def _free_space(self) -> bool:
        """Whether the next step may pass without physics: the cables and objects were found
        at rest (:meth:`_note_rest`) and nothing has changed since, no moving robot link comes
        within ``free_space_clearance_m`` of another body (their bounding boxes: cables,
        objects, the table, hubs), so that nothing can touch, and every closed gripper holds
        one foreground object (:meth:`_grip`), which counts as the robot's, moves with the
        fingers and keeps as clear. A clearance of 0 turns it off."""
        if self.free_space_clearance_m <= 0.0 or any(a not in self._held for a in self._gripping):
            return False
        if self._rest_revision != self.world.revision:
            return False
        return self.world.robot_clear(self.free_space_clearance_m, tuple(self._held.values()))

    def _note_rest(self) -> None:
        """After a physics step with the robot clear of everything: count it into
        the current window of ``rest_window_s``; at the window's end, the world is at rest if
        no cable link or object centre moved ``rest_motion_m`` over it (it jitters by far
        less; something pushed, sliding or falling moves more). An object in a gripper moves
        with the robot and is left out. A step with the robot near them, a change from
        outside, or an object taken or let go, starts the window again."""
        if self.free_space_clearance_m <= 0.0:
            return
        world = self.world
        carried = tuple(self._held.values())
        if not world.robot_clear(self.free_space_clearance_m, carried):
            self._rest_window = None
            return
        window = self._rest_window
        if window is None or world.revision != window.revision + 1 or window.carried != carried:
            self._rest_window = _RestWindow(
                world.revision, world.movable_positions(carried), 0, carried
            )
            return
        if window.steps + 1 < self._rest_window_steps:
            self._rest_window = window._replace(revision=world.revision, steps=window.steps + 1)
            return
        moved = np.linalg.norm(world.movable_positions(carried) - window.positions, axis=1)
        if len(moved) == 0 or float(moved.max()) < self._rest_motion_m:
            self._rest_revision = world.revision
        self._rest_window = None

    def _physics_step(self, finger_targets: Mapping[str, float] | None = None) -> None:
        """One physics step, the active motion's targets set for the end of it, and the
        motion's progress checked after it (each arm's, for a bimanual motion: it ends when
        both arms are at their goals, and fails, holding both, as soon as one fails).
        ``finger_targets``: the openings of the grippers a gripper command is moving.

        In free space (:meth:`_free_space`) the step passes without physics: the moving arms
        are set to their targets, the objects they hold moved with their fingers, the fingers
        of ``finger_targets`` a step of the finger speed nearer theirs, the rest of the world
        stays as it is (as a step would leave it), and the clock goes on."""
        active = self._active
        skip = self._free_space()
        in_hand = self._held_in_hand() if skip and self._held else {}
        if active is not None:
            t_next = self.now_s() + self._dt - self._started_at
            for traj in active:
                q, qd = self._target(traj, t_next)
                self._drive_arm(traj.arm, q, qd)
                if skip:
                    for j, v, w in zip(self._arm_idx[traj.arm], q, qd, strict=True):
                        p.resetJointState(
                            self._body, j, float(v), float(w), physicsClientId=self._client
                        )
        if skip:
            self._carry(in_hand)
            self._move_fingers_freely(finger_targets or {})
            self.world.advance_clock(self._dt)
            self.skipped_s += self._dt
        else:
            self.world.step(self._dt)
            self._note_rest()
        if active is None:
            return
        elapsed = self.now_s() - self._started_at
        arrived = 0
        for traj in active:
            at_goal, failure = self._progress(traj, elapsed)
            if failure is not None:
                for held in active:
                    self._hold_arm(held.arm, self._measured(held.arm))
                self._finish(MotionOutcome(ExecutionStatus.EXECUTION_FAILURE, failure))
                return
            arrived += at_goal
        if arrived == len(active):
            self._finish(MotionOutcome.success())

    def _progress(self, traj: JointTrajectory, elapsed: float) -> tuple[bool, str | None]:
        """Whether ``traj``'s arm is at its goal ``elapsed`` after the motion's start, and why
        it has failed (None while it has not), from one reading of its joints."""
        target, _ = self._target(traj, elapsed)
        error = np.abs(self._measured(traj.arm) - target)
        worst = int(np.argmax(error))
        if elapsed >= traj.duration_s and error[worst] <= self.goal_tolerance_rad:
            return True, None
        if error[worst] > self.lag_limit_rad:
            return False, (
                f"the {traj.arm} arm is blocked: joint {CHAIN_ORDER[worst]} lags its "
                f"target by {error[worst]:.3f} rad at {elapsed:.2f} s of "
                f"{traj.duration_s:.2f} s"
            )
        if elapsed >= traj.duration_s + self.settle_limit_s:
            return False, (
                f"the {traj.arm} arm did not reach its goal: joint {CHAIN_ORDER[worst]} "
                f"is {error[worst]:.4f} rad off {self.settle_limit_s:.2f} s after the end"
            )
        return False, None

    def motion_status(self) -> MotionStatus:
        return MotionStatus(self._active is not None, self._outcome)

    def cancel(self) -> None:
        if self._active is not None:
            for traj in self._active:
                self._hold_arm(traj.arm, self._measured(traj.arm))
            self._active = None
            self._outcome = MotionOutcome(ExecutionStatus.CANCELLED, "cancelled on request")

    def set_gripper(self, arm: str, opening_m: float) -> MotionOutcome:
        return self.set_grippers({arm: opening_m})

    def set_grippers(self, openings: Mapping[str, float]) -> MotionOutcome:
        """Both grippers (or one) at once, in the same physics steps: each is done when its
        fingers reach the opening or stall on something they hold."""
        self._check_open()
        for arm in openings:
            if arm not in ARMS:
                return MotionOutcome(ExecutionStatus.PRECONDITION_FAILURE, f"unknown arm {arm!r}")
        if self._active is not None:
            return MotionOutcome(
                ExecutionStatus.PRECONDITION_FAILURE,
                f"the {' and '.join(openings)} gripper waits for the running motion",
            )
        targets = {arm: float(opening) for arm, opening in openings.items()}
        for arm, target in targets.items():
            self._drive_fingers(arm, target)
        window = max(1, round(_STALL_WINDOW_S / self._dt))
        history = {arm: [self._finger_positions(arm)] for arm in targets}
        pending = set(targets)
        t0 = self.now_s()
        while pending and self.now_s() - t0 < self.gripper_timeout_s:
            self._physics_step({arm: targets[arm] for arm in pending})
            for arm in sorted(pending):
                target = targets[arm]
                fingers = self._finger_positions(arm)
                history[arm].append(fingers)
                if np.all(np.abs(fingers - target) <= self.gripper_tolerance_m):
                    pending.discard(arm)
                elif len(history[arm]) > window and np.all(
                    np.abs(fingers - history[arm][-1 - window]) < _STALL_MOVE_M
                ):
                    log.debug("%s gripper stopped at %s m (holding something)", arm, fingers)
                    if target < fingers.mean():
                        self._grip(arm)
                    pending.discard(arm)
        if pending:
            arm = sorted(pending)[0]
            return MotionOutcome(
                ExecutionStatus.EXECUTION_FAILURE,
                f"the {arm} gripper did not reach {targets[arm]:.4f} m within "
                f"{self.gripper_timeout_s} s",
            )
        return MotionOutcome.success()

    def _move_fingers_freely(self, targets: Mapping[str, float]) -> None:
        """The fingers' part of a step in free space: those of each gripper in ``targets`` set
        at most the finger speed's worth nearer its opening (as the motors would)."""
        reach = self.finger_speed_m_s * self._dt
        for arm, target in targets.items():
            for j, x in zip(self._finger_idx[arm], self._finger_positions(arm), strict=True):
                move = float(np.clip(target - x, -reach, reach))
                arrives = abs(target - x) <= reach
                speed = 0.0 if arrives else float(np.sign(move)) * self.finger_speed_m_s
                p.resetJointState(self._body, j, x + move, speed, physicsClientId=self._client)

    def joint_state(self) -> dict[str, np.ndarray]:
        self._check_open()
        return {arm: self._measured(arm) for arm in ARMS}

    def gripper_state(self) -> dict[str, float]:
        self._check_open()
        return {arm: float(self._finger_positions(arm).mean()) for arm in ARMS}

    def capture_image(self) -> np.ndarray:
        """The overhead image with the arms parked for it (see the module docstring)."""
        self._check_open()
        saved = {arm: self._states(self._arm_idx[arm]) for arm in ARMS}
        c = self._client
        try:
            for arm in ARMS:
                for j, v in zip(self._arm_idx[arm], self._park[arm], strict=True):
                    p.resetJointState(self._body, j, float(v), 0.0, physicsClientId=c)
            return render(
                self.world, self.camera, self._rng, textured=self.textured, cache=self._layers
            )
        finally:
            for arm, (q, qd) in saved.items():
                for j, v, w in zip(self._arm_idx[arm], q, qd, strict=True):
                    p.resetJointState(self._body, j, float(v), float(w), physicsClientId=c)

    def step(self, seconds: float) -> None:
        """Simulate ``seconds``, in whole physics steps (a remainder is carried over)."""
        self._check_open()
        self._pending_s += max(0.0, float(seconds))
        n = int(self._pending_s / self._dt + 1e-9)
        self._pending_s -= n * self._dt
        for _ in range(n):
            self._physics_step()

    def now_s(self) -> float:
        return self.world.sim_time_s

    def close(self) -> None:
        self._closed = True
        self._active = None
        self.world.close()


@register_backend("pybullet")
def build_pybullet_backend(
    *, kin: YumiKinematics, cfg: RobotConfig, world: SimWorld, camera: Camera, **options: object
) -> PybulletBackend:
    """The pybullet backend for the factory: ``world``'s robot, both arms reset to the
    kinematics' current joints (so that the gate and the simulation agree from the start);
    ``options`` go to :class:`PybulletBackend`."""
    del cfg  # the world carries the cell's configuration
    joints = {arm: kin.arm_joints(arm) for arm in ARMS}
    return PybulletBackend(world, camera, joints=joints, **options)  # type: ignore[arg-type]
