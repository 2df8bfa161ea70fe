"""The pybullet world of the simulated cell: table, hubs, plugs, cables, objects, the robot.

A cable is a chain of capsules, each its own rigid body, joined end to end by point-to-point
constraints (so it bends but does not stretch), stiffened by soft point-to-point constraints
between every link and the one two further on (holding the laid-out bend up to a force limit).
Rolling and spinning friction stop the round links rolling; collisions between neighbouring
links are off. Both end links are held by fixed constraints to their hubs. A cable is laid
along a centreline on the table; where it crosses a cable laid before it (or an earlier part
of itself) it is lifted over it, with a gentle ramp, and the world is then let settle.

The YuMi (optional) is loaded from its URDF with both arms parked out of the camera's view,
each gripper's two fingers coupled as the URDF's ``<mimic>`` says. Distractors (background
clutter) are fixed boxes and cylinders on the bare table.
Cables are invisible to pybullet's renderer (except in the GUI): :mod:`app.sim.scene_render`
draws them as smooth tubes from the
chains' joint points (:meth:`SimWorld.cable_points`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial import cKDTree

from app.errors import TraceError
from app.sim.cell_config import RGB, CellConfig
from app.sim.pybullet_quiet import p

logger = logging.getLogger(__name__)

_LAY_STEP_M = 0.001
"""Resampling step of a centreline while lifting it over crossings."""
_RAMP_SLOPE = 0.25
"""Steepest slope of a lifted cable's ramp."""
_SELF_ARC_GAP_M = 0.03
"""Parts of one cable less than this far apart along it never count as crossing each other."""
_END_LINKS_OFF_HUB = 2
"""How many links at each cable end do not collide with the hub they are held by."""


_FINGER_GEAR_RATIO = -1.0
"""pybullet's gear constraint keeps ``ratio * v_first + v_second`` at 0: -1 moves both
fingers alike."""
_FINGER_GEAR_FORCE_N = 100.0
"""The most the coupling may push (five times a finger's motor)."""
_FINGER_GEAR_ERP = 0.2
"""Share of a difference between the fingers' positions corrected per step."""


class WorldError(TraceError):
    """A world cannot be built as asked (a cable too short, a centreline off the table)."""


@dataclass(frozen=True)
class Hub:
    """A hub's placement: its box centre on the table (world x, y)."""

    x_m: float
    y_m: float


@dataclass(frozen=True)
class ObjectSpec:
    """A foreground object to drop: a box (``size_xy_m`` its sides) or a cylinder (diameter)."""

    kind: str
    """``"box"`` or ``"cylinder"``."""
    x_m: float
    y_m: float
    yaw_rad: float
    size_xy_m: tuple[float, float]
    height_m: float
    colour_rgb: RGB


@dataclass(frozen=True)
class Cable:
    """One cable in the world: its link bodies (first connector first) and link length."""

    links: tuple[int, ...]
    link_length_m: float


@dataclass(frozen=True)
class SimObject:
    """A dropped object and its body."""

    spec: ObjectSpec
    body: int


def _polyline_length(pts: np.ndarray) -> float:
    """Arc length of a polyline."""
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


def resample(pts: np.ndarray, step: float) -> np.ndarray:
    """A polyline resampled at (about) ``step`` along its arc, both ends kept."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    n = max(2, int(np.ceil(s[-1] / step)) + 1)
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, pts[:, k]) for k in range(pts.shape[1])])


def smooth_centreline(joints: np.ndarray, step: float) -> np.ndarray:
    """A C2 curve through a chain's joint points (cubic spline over chord length), sampled
    about ``step`` apart along it; its ends are the chain's ends."""
    seg = np.linalg.norm(np.diff(joints, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    pts = joints[keep]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    spline = CubicSpline(s, pts, bc_type="natural")
    n = max(2, int(np.ceil(s[-1] / step)) + 1)
    return spline(np.linspace(0.0, s[-1], n))


def _ramp(z: np.ndarray, ds: float) -> np.ndarray:
    """The lowest profile >= ``z`` whose slope stays below the ramp slope (a cone dilation)."""
    out = z.copy()
    drop = _RAMP_SLOPE * ds
    for k in range(1, len(out)):
        out[k] = max(out[k], out[k - 1] - drop)
    for k in range(len(out) - 2, -1, -1):
        out[k] = max(out[k], out[k + 1] - drop)
    return out


def lay_centrelines(
    centrelines_xy: list[np.ndarray], diameter_m: float, surface_z_m: float, gap_m: float
) -> list[np.ndarray]:
    """3-D centrelines on the table, each cable lifted over those before it and itself.

    A point closer than one diameter (in x, y) to an earlier cable's point, or to a point of
    its own more than a few cm earlier along it, goes one diameter (plus ``gap_m``) above it;
    the lifts are joined to the table by ramps.
    """
    base = surface_z_m + 0.5 * diameter_m + gap_m
    near = 1.05 * diameter_m
    lift = diameter_m + gap_m
    laid: list[np.ndarray] = []
    for xy in centrelines_xy:
        pts = resample(np.asarray(xy, dtype=float), _LAY_STEP_M)
        z = np.full(len(pts), base)
        others = [(cKDTree(q[:, :2]), q[:, 2]) for q in laid]
        gap_idx = int(_SELF_ARC_GAP_M / _LAY_STEP_M)
        pairs = cKDTree(pts).query_pairs(near, output_type="ndarray")
        pairs = pairs[np.abs(pairs[:, 0] - pairs[:, 1]) > gap_idx]
        pairs = np.sort(pairs, axis=1)
        pairs = pairs[np.argsort(pairs[:, 1])]
        for _ in range(2):  # a lift can move a ramp under another crossing: redo once
            req = np.full(len(pts), base)
            for tree, zq in others:
                dist, idx = tree.query(pts, distance_upper_bound=near)
                hit = np.isfinite(dist)
                req[hit] = np.maximum(req[hit], zq[idx[hit]] + lift)
            req = np.maximum(req, z)
            for early, late in pairs:
                req[late] = max(req[late], req[early] + lift)
            z = _ramp(req, _LAY_STEP_M)
        laid.append(np.column_stack([pts, z]))
    return laid


def _chain_points(pts: np.ndarray, link_length: float) -> tuple[np.ndarray, float]:
    """Joint points of a chain of equal links along a polyline, from its first point to its last.

    The link length is adjusted (by bisection) so that the chain ends on the last point.
    """
    n = max(2, round(_polyline_length(pts) / link_length))
    dense = resample(pts, min(link_length / 20.0, 0.0005))

    window = 200  # dense samples searched ahead for the next joint (then all the rest)

    def walk(length: float) -> np.ndarray:
        out = [dense[0]]
        k = 0
        while len(out) <= n and k < len(dense) - 1:
            cur = out[-1]
            beyond: np.ndarray = np.zeros(0, dtype=int)
            for ahead in (dense[k + 1 : k + 1 + window], dense[k + 1 :]):
                beyond = np.nonzero(np.linalg.norm(ahead - cur, axis=1) >= length)[0]
                if len(beyond):
                    break
            if len(beyond) == 0:
                break
            j = k + 1 + int(beyond[0])
            a, b = dense[j - 1], dense[j]
            # the point of segment a-b at distance `length` from cur
            ab, ac = b - a, a - cur
            qa, qb, qc = ab @ ab, 2.0 * ab @ ac, ac @ ac - length**2
            t = (-qb + np.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa) if qa > 0 else 0.0
            out.append(a + np.clip(t, 0.0, 1.0) * ab)
            k = j - 1
        return np.array(out)

    # the longest link length whose walk still makes n links ends the chain on the last point
    lo, hi = 0.5 * link_length, 1.5 * link_length
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if len(walk(mid)) < n + 1:
            hi = mid  # ran out of cable: links too long
        else:
            lo = mid
    best = walk(lo)
    if len(best) < n + 1:
        raise WorldError("could not lay a chain of links along a cable's centreline")
    best = best[: n + 1]
    best[-1] = dense[-1]
    return best, lo


def _quat_z_to(d: np.ndarray) -> list[float]:
    """Quaternion (x, y, z, w) turning the z axis onto the unit vector ``d``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.clip(z @ d, -1.0, 1.0))
    axis = np.cross(z, d)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return [0.0, 0.0, 0.0, 1.0] if c > 0 else [1.0, 0.0, 0.0, 0.0]
    half = 0.5 * np.arctan2(s, c)
    return [*(axis / s * np.sin(half)).tolist(), float(np.cos(half))]


class SimWorld:
    """A pybullet world of the cell; ``close()`` (or ``with``) disconnects it."""

    def __init__(self, cell: CellConfig, gui: bool = False) -> None:
        """Connect (DIRECT unless ``gui``), set the physics up and add the table."""
        self.cell = cell
        self.gui = gui
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        sim = cell.simulation
        p.resetSimulation(physicsClientId=self.client)
        p.setGravity(0.0, 0.0, -sim.gravity_m_s2, physicsClientId=self.client)
        p.setPhysicsEngineParameter(
            fixedTimeStep=sim.timestep_s,
            numSolverIterations=sim.solver_iterations,
            numSubSteps=0,
            enableConeFriction=int(sim.cone_friction),
            contactBreakingThreshold=sim.contact_breaking_threshold_m,
            physicsClientId=self.client,
        )
        self.hubs: list[tuple[Hub, int]] = []
        self.plugs: list[int] = []
        self.cables: list[Cable] = []
        self.objects: list[SimObject] = []
        self.distractors: list[SimObject] = []
        self.robot: int | None = None
        self.sim_time_s = 0.0
        # Counts what changes the world's dynamics: physics steps and bodies added. A backend
        # that skips steps while the world is at rest re-checks that rest when it changed.
        self.revision = 0
        self._moving_links: list[int] | None = None
        tb = cell.table
        half = [tb.size_x_m / 2, tb.size_y_m / 2, tb.thickness_m / 2]
        self.table = self._static_box(
            half,
            [tb.centre_x_m, tb.centre_y_m, tb.surface_z_m - tb.thickness_m / 2],
            tb.colour_rgb,
            collide=True,
        )
        p.changeDynamics(
            self.table, -1, lateralFriction=tb.lateral_friction, physicsClientId=self.client
        )

    def __enter__(self) -> SimWorld:
        """Use as a context manager."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Disconnect."""
        self.close()

    def close(self) -> None:
        """Disconnect from pybullet (idempotent)."""
        if self.client >= 0 and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = -1

    def _static_box(
        self, half: list[float], pos: list[float], rgb: RGB, collide: bool, yaw: float = 0.0
    ) -> int:
        """A fixed box, optionally without collision (visual only)."""
        c = self.client
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=[*rgb, 1.0], physicsClientId=c
        )
        col = (
            p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
            if collide
            else -1
        )
        orn = p.getQuaternionFromEuler([0.0, 0.0, yaw])
        return p.createMultiBody(0.0, col, vis, pos, orn, physicsClientId=c)

    def add_robot(self) -> int:
        """Load the YuMi (fixed base, world frame) with both arms parked; returns its body.

        Raises:
            WorldError: the URDF cannot be loaded, or a parked joint is outside its limits.
        """
        c, rob = self.client, self.cell.robot
        urdf = self.cell.source_dir / rob.urdf_file
        try:
            body = p.loadURDF(str(urdf), useFixedBase=True, physicsClientId=c)
        except p.error as exc:
            raise WorldError(f"cannot load the robot from {urdf}: {exc}") from exc
        joints = {}
        for j in range(p.getNumJoints(body, physicsClientId=c)):
            info = p.getJointInfo(body, j, physicsClientId=c)
            joints[info[1].decode()] = (j, info[8], info[9])
        for arm, park in (("r", rob.park_right_rad), ("l", rob.park_left_rad)):
            for number, value in enumerate(park, start=1):
                name = f"yumi_joint_{number}_{arm}"
                if name not in joints:
                    raise WorldError(f"{urdf} has no joint {name}")
                j, lo, hi = joints[name]
                if not lo <= value <= hi:
                    raise WorldError(f"parked {name} = {value} is outside [{lo}, {hi}]")
                p.resetJointState(body, j, value, physicsClientId=c)
                p.setJointMotorControl2(
                    body, j, p.POSITION_CONTROL, targetPosition=value, physicsClientId=c
                )
        self._couple_fingers(body, joints)
        self.robot = body
        self.revision += 1
        return body

    def _couple_fingers(self, body: int, joints: dict[str, tuple[int, float, float]]) -> None:
        """Make each gripper's second finger mirror its first, as the URDF's ``<mimic>`` says
        and pybullet ignores: a gear constraint between the two finger joints (without it an
        object held between them slides sideways, both fingers with it)."""
        c = self.client
        for arm in ("r", "l"):
            first, second = f"gripper_{arm}_joint", f"gripper_{arm}_joint_m"
            if first not in joints or second not in joints:
                raise WorldError(f"the robot has no finger joints {first} and {second}")
            gear = p.createConstraint(
                body,
                joints[first][0],
                body,
                joints[second][0],
                p.JOINT_GEAR,
                [1.0, 0.0, 0.0],
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0],
                physicsClientId=c,
            )
            p.changeConstraint(
                gear,
                gearRatio=_FINGER_GEAR_RATIO,
                maxForce=_FINGER_GEAR_FORCE_N,
                erp=_FINGER_GEAR_ERP,
                physicsClientId=c,
            )

    def add_hub(self, hub: Hub) -> int:
        """A black hub box fixed on the table, its long side along x; returns its body."""
        h = self.cell.hubs
        half = [h.along_m / 2, h.across_m / 2, h.height_m / 2]
        z = self.cell.table.surface_z_m + h.height_m / 2
        body = self._static_box(half, [hub.x_m, hub.y_m, z], h.colour_rgb, collide=True)
        self.hubs.append((hub, body))
        self.revision += 1
        return body

    def _nearest_hub(self, xy: np.ndarray) -> int:
        """The body of the hub nearest to a point."""
        if not self.hubs:
            raise WorldError("add the hubs before the cables: a cable's ends are held by hubs")
        d = [np.hypot(h.x_m - xy[0], h.y_m - xy[1]) for h, _ in self.hubs]
        return self.hubs[int(np.argmin(d))][1]

    def add_cables(self, centrelines_xy: list[np.ndarray]) -> None:
        """Lay cables along centrelines on the table (later ones over earlier ones).

        Each cable's ends are held by the hubs nearest to them, with a plug over each end.
        """
        cab = self.cell.cable
        laid = lay_centrelines(
            centrelines_xy, cab.diameter_m, self.cell.table.surface_z_m, cab.lay_gap_m
        )
        for pts in laid:
            if _polyline_length(pts) < 4 * cab.link_length_m:
                raise WorldError("a cable centreline is shorter than 4 links")
            self.cables.append(self._add_chain(pts))
        self.revision += 1
        logger.debug("laid %d cables, %d links", len(self.cables), self.n_links)

    @property
    def n_links(self) -> int:
        """Links in all cables."""
        return sum(len(c.links) for c in self.cables)

    def _add_chain(self, pts: np.ndarray) -> Cable:
        """One capsule chain along a 3-D polyline, held at both ends, plugs over them."""
        c, cab = self.client, self.cell.cable
        joints, length = _chain_points(pts, cab.link_length_m)
        r = cab.radius_m
        col = p.createCollisionShape(p.GEOM_CAPSULE, radius=r, height=length, physicsClientId=c)
        mass = cab.mass_per_m_kg * length
        centres = 0.5 * (joints[1:] + joints[:-1])
        dirs = np.diff(joints, axis=0) / length
        links = []
        for centre, d in zip(centres, dirs, strict=True):
            body = p.createMultiBody(
                mass, col, -1, centre.tolist(), _quat_z_to(d), physicsClientId=c
            )
            p.changeDynamics(
                body,
                -1,
                lateralFriction=cab.lateral_friction,
                rollingFriction=cab.rolling_friction,
                spinningFriction=cab.spinning_friction,
                linearDamping=cab.linear_damping,
                angularDamping=cab.angular_damping,
                physicsClientId=c,
            )
            if not self.gui:  # drawn by app.sim.scene_render, not by pybullet
                p.changeVisualShape(body, -1, rgbaColor=[1, 1, 1, 0], physicsClientId=c)
            links.append(body)
        half = [0.0, 0.0, length / 2]
        for k in range(len(links) - 1):
            p.createConstraint(
                links[k],
                -1,
                links[k + 1],
                -1,
                p.JOINT_POINT2POINT,
                [0, 0, 0],
                half,
                [0.0, 0.0, -length / 2],
                physicsClientId=c,
            )
            for j in range(k + 1, min(k + 3, len(links))):
                p.setCollisionFilterPair(links[k], links[j], -1, -1, 0, physicsClientId=c)
        if cab.bend_max_force_n > 0:
            for k in range(len(links) - 2):
                pos_k, orn_k = p.getBasePositionAndOrientation(links[k], physicsClientId=c)
                inv_p, inv_o = p.invertTransform(pos_k, orn_k)
                local, _ = p.multiplyTransforms(inv_p, inv_o, centres[k + 2].tolist(), [0, 0, 0, 1])
                cid = p.createConstraint(
                    links[k],
                    -1,
                    links[k + 2],
                    -1,
                    p.JOINT_POINT2POINT,
                    [0, 0, 0],
                    local,
                    [0, 0, 0],
                    physicsClientId=c,
                )
                p.changeConstraint(cid, maxForce=cab.bend_max_force_n, physicsClientId=c)
        for end in (0, -1):
            hub = self._nearest_hub(joints[end])
            pos, orn = p.getBasePositionAndOrientation(links[end], physicsClientId=c)
            hub_pos, hub_orn = p.getBasePositionAndOrientation(hub, physicsClientId=c)
            inv_p, inv_o = p.invertTransform(hub_pos, hub_orn)
            lp, lo = p.multiplyTransforms(inv_p, inv_o, pos, orn)
            p.createConstraint(
                hub,
                -1,
                links[end],
                -1,
                p.JOINT_FIXED,
                [0, 0, 0],
                lp,
                [0, 0, 0],
                lo,
                physicsClientId=c,
            )
            ends = links[:_END_LINKS_OFF_HUB] if end == 0 else links[-_END_LINKS_OFF_HUB:]
            for link in ends:
                p.setCollisionFilterPair(hub, link, -1, -1, 0, physicsClientId=c)
            self._add_plug(joints[end], dirs[end] * (1 if end == 0 else -1))
        return Cable(tuple(links), length)

    def _add_plug(self, connector: np.ndarray, direction: np.ndarray) -> None:
        """A visual-only plug box from the connector into the workspace along ``direction``."""
        h = self.cell.hubs
        d = np.array([direction[0], direction[1]])
        d /= np.linalg.norm(d)
        centre = connector[:2] + d * h.plug_length_m / 2
        half = [h.plug_length_m / 2, h.plug_width_m / 2, h.plug_height_m / 2]
        z = self.cell.table.surface_z_m + h.plug_height_m / 2
        yaw = float(np.arctan2(d[1], d[0]))
        self.plugs.append(
            self._static_box(half, [*centre.tolist(), z], h.plug_colour_rgb, False, yaw)
        )

    def cable_points(self, index: int) -> np.ndarray:
        """(n_links + 1, 3) joint points of a cable, from its first connector to its second."""
        c = self.client
        cab = self.cables[index]
        ends = []
        for body in cab.links:
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
            rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            axis = rot[:, 2] * cab.link_length_m / 2
            ends.append((np.array(pos) - axis, np.array(pos) + axis))
        starts = np.array([e[0] for e in ends])
        stops = np.array([e[1] for e in ends])
        inner = 0.5 * (stops[:-1] + starts[1:])
        return np.vstack([starts[:1], inner, stops[-1:]])

    def all_cable_points(self) -> list[np.ndarray]:
        """:meth:`cable_points` of every cable."""
        return [self.cable_points(i) for i in range(len(self.cables))]

    def top_of_cables_near(self, x: float, y: float, radius: float) -> float:
        """Highest cable surface within ``radius`` (x, y) of a point, else the table top."""
        top = self.cell.table.surface_z_m
        for pts in self.all_cable_points():
            near = np.hypot(pts[:, 0] - x, pts[:, 1] - y) <= radius
            if np.any(near):
                top = max(top, float(pts[near, 2].max()) + self.cell.cable.radius_m)
        return top

    def _shapes(self, spec: ObjectSpec) -> tuple[int, int]:
        """The collision and visual shapes of a box or a cylinder."""
        c = self.client
        sx, sy = spec.size_xy_m
        if spec.kind == "box":
            half = [sx / 2, sy / 2, spec.height_m / 2]
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
            vis = p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=[*spec.colour_rgb, 1], physicsClientId=c
            )
        elif spec.kind == "cylinder":
            col = p.createCollisionShape(
                p.GEOM_CYLINDER, radius=sx / 2, height=spec.height_m, physicsClientId=c
            )
            vis = p.createVisualShape(
                p.GEOM_CYLINDER,
                radius=sx / 2,
                length=spec.height_m,
                rgbaColor=[*spec.colour_rgb, 1],
                physicsClientId=c,
            )
        else:
            raise WorldError(f"unknown object kind {spec.kind!r}: use 'box' or 'cylinder'")
        return col, vis

    def add_distractor(self, spec: ObjectSpec) -> SimObject:
        """A distractor lying on the bare table (a cable tie, a label, a screw): fixed there,
        it collides but does not move when touched."""
        col, vis = self._shapes(spec)
        orn = p.getQuaternionFromEuler([0.0, 0.0, spec.yaw_rad])
        z = self.cell.table.surface_z_m + spec.height_m / 2
        body = p.createMultiBody(
            0.0, col, vis, [spec.x_m, spec.y_m, z], orn, physicsClientId=self.client
        )
        obj = SimObject(spec, body)
        self.distractors.append(obj)
        self.revision += 1
        return obj

    def drop_object(self, spec: ObjectSpec) -> SimObject:
        """Create a foreground object just above whatever lies under it; it falls when stepped."""
        c, ob = self.client, self.cell.objects
        col, vis = self._shapes(spec)
        sx, sy = spec.size_xy_m
        reach = 0.5 * float(np.hypot(sx, sy))
        z = self.top_of_cables_near(spec.x_m, spec.y_m, reach) + ob.drop_height_m
        orn = p.getQuaternionFromEuler([0.0, 0.0, spec.yaw_rad])
        body = p.createMultiBody(
            ob.mass_kg,
            col,
            vis,
            [spec.x_m, spec.y_m, z + spec.height_m / 2],
            orn,
            physicsClientId=c,
        )
        p.changeDynamics(
            body,
            -1,
            lateralFriction=ob.lateral_friction,
            rollingFriction=ob.rolling_friction,
            spinningFriction=ob.spinning_friction,
            physicsClientId=c,
        )
        obj = SimObject(spec, body)
        self.objects.append(obj)
        self.revision += 1
        return obj

    def object_pose(self, obj: SimObject) -> tuple[np.ndarray, np.ndarray]:
        """An object's position and 3x3 rotation in the world."""
        pos, orn = p.getBasePositionAndOrientation(obj.body, physicsClientId=self.client)
        rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return np.array(pos), rot

    def step(self, seconds: float) -> None:
        """Simulate ``seconds`` (rounded to whole time steps)."""
        n = round(seconds / self.cell.simulation.timestep_s)
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client)
        self.sim_time_s += n * self.cell.simulation.timestep_s
        self.revision += n

    def advance_clock(self, seconds: float) -> None:
        """Let ``seconds`` pass without a physics step: for a world whose movable bodies are at
        rest and untouched (the pybullet backend's free space), which a step would leave as
        they are."""
        self.sim_time_s += seconds

    def _movable_bodies(self) -> list[int]:
        """The bodies the physics moves, but the robot: cable links and foreground objects."""
        return [b for cab in self.cables for b in cab.links] + [o.body for o in self.objects]

    def movable_positions(self, leaving_out: Sequence[int] = ()) -> np.ndarray:
        """(n, 3) centres of the cable links and foreground objects, in a fixed order, but the
        bodies ``leaving_out`` (objects the robot holds)."""
        c = self.client
        bodies = [b for b in self._movable_bodies() if b not in leaving_out]
        return np.array(
            [p.getBasePositionAndOrientation(b, physicsClientId=c)[0] for b in bodies]
        ).reshape(-1, 3)

    def robot_clear(self, clearance_m: float, carried: Sequence[int] = ()) -> bool:
        """Whether no moving robot link's bounding box, grown by ``clearance_m``, overlaps any
        other body's (pybullet's broadphase boxes: cables, objects, the table, hubs, anything
        added); True without a robot. The fixed base is left out: it stands where it stands.
        The bodies ``carried`` (objects in the robot's hand) count as the robot's: their boxes
        too must keep clear of everything but the robot and each other."""
        if self.robot is None:
            return True
        c, body = self.client, self.robot
        own = {body, *carried}
        parts = [(body, k) for k in self._moving_robot_links()] + [(b, -1) for b in carried]
        for part, link in parts:
            lo, hi = p.getAABB(part, link, physicsClientId=c)
            hits = p.getOverlappingObjects(
                [v - clearance_m for v in lo], [v + clearance_m for v in hi], physicsClientId=c
            )
            if hits and any(b not in own for b, _ in hits):
                return False
        return True

    def _moving_robot_links(self) -> list[int]:
        """The robot's links with a joint that moves between them and the base."""
        if self._moving_links is None:
            c, body = self.client, self.robot
            moving: list[int] = []
            for k in range(p.getNumJoints(body, physicsClientId=c)):
                info = p.getJointInfo(body, k, physicsClientId=c)
                if info[2] != p.JOINT_FIXED or info[16] in moving:
                    moving.append(k)
            self._moving_links = moving
        return self._moving_links

    def settle(self) -> None:
        """Simulate the configured settle time."""
        self.step(self.cell.simulation.settle_time_s)
