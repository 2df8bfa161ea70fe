"""Speed of the simulated cell (a measurement, not a test): :func:`sim_benchmark`.

One Divergence Push straight across the middle of a tier-4 scene (4 cables, the robot loaded)
is planned by the skill and run through the gated pybullet backend; its simulated time against
the wall time it took is the real-time factor (at least 1: the simulation keeps up with the
robot). A push the cables block still counts (its row "completed" says so). How local the
push is: the largest horizontal displacement of the cables near its path and farther away
(:func:`displacement_by_distance`). Then a second of the idle scene (the cost of the cables
alone) and one 1920 x 1080 capture (the arms parked for it, rendered, put back) are timed, and
a second one, which draws the cables over the first one's picture of the rest.
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Sequence

import numpy as np

from app.backends.backend import BackendError
from app.backends.camera_projection import CameraTableProjection, straight_push_plan
from app.backends.gated_backend import GatedBackend
from app.backends.pybullet_backend import build_pybullet_backend
from app.robot.kinematics import YumiKinematics
from app.robot.robot_config import load_robot_config
from app.sim.camera import Camera, load_camera_config
from app.sim.cell_config import load_cell_config
from app.sim.sim_scene import make_sim_scene
from skills.divergence_push import DivergencePush
from skills.sequence import execute_plan

log = logging.getLogger(__name__)

#: Half the benchmark push's length on the table (it runs along y through the workspace middle).
_PUSH_HALF_M = 0.06
#: Simulated time of the idle scene (no motion) that is timed after the push.
_IDLE_S = 1.0
#: Distance bands from the push's path (m) for the displacement rows.
_BANDS_M = ((0.0, 0.03), (0.03, 0.10), (0.10, float("inf")))


def displacement_by_distance(
    before: Sequence[np.ndarray],
    after: Sequence[np.ndarray],
    path_xy: np.ndarray,
    bands_m: Sequence[tuple[float, float]] = _BANDS_M,
) -> list[float]:
    """For each band ``[lo, hi)`` of distance from the polyline ``path_xy`` (table x, y, m):
    the largest horizontal displacement (m) of a cable point that lay in it before (0 where
    none did). ``before`` and ``after`` hold each cable's (n, 3) points, the same points."""
    pts = np.vstack([b[:, :2] for b in before])
    moved = np.linalg.norm(np.vstack([a[:, :2] for a in after]) - pts, axis=1)
    dist = np.full(len(pts), np.inf)
    for a, b in itertools.pairwise(path_xy):
        ab = b - a
        t = np.clip(((pts - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        dist = np.minimum(dist, np.linalg.norm(pts - (a + t[:, None] * ab), axis=1))
    out = []
    for lo, hi in bands_m:
        sel = (dist >= lo) & (dist < hi)
        out.append(float(moved[sel].max()) if sel.any() else 0.0)
    return out


def sim_benchmark(seed: int) -> list[tuple[str, float]]:
    """The simulated cell's speed on the tier-4 scene of ``seed`` (see the module docstring):
    rows of (what, value), times in seconds."""
    cell = load_cell_config()
    camera_cfg = load_camera_config()
    robot_cfg = load_robot_config()
    _, _, world = make_sim_scene(4, seed, "none", cell, camera_cfg, robot=True)
    kin = YumiKinematics(robot_cfg)
    camera = Camera(camera_cfg)
    inner = build_pybullet_backend(kin=kin, cfg=robot_cfg, world=world, camera=camera)
    backend = GatedBackend(inner, kin, robot_cfg)
    try:
        projection = CameraTableProjection(camera, cell.table.surface_z_m)
        x_m = 0.5 * (robot_cfg.workspace.x_min_m + robot_cfg.workspace.x_max_m)
        push = straight_push_plan(projection, (x_m, -_PUSH_HALF_M), (x_m, 0.0), (x_m, _PUSH_HALF_M))
        plan = DivergencePush(kin, robot_cfg).plan(push, projection)
        if not plan.ok:
            raise BackendError(f"benchmark push cannot be planned: {plan.outcome.message}")
        before = world.all_cable_points()
        t_sim0, t_wall0, free0 = backend.now_s(), time.perf_counter(), inner.skipped_s
        outcome = execute_plan(backend, plan)
        wall_s = time.perf_counter() - t_wall0
        sim_s = backend.now_s() - t_sim0
        free_s = inner.skipped_s - free0
        path_xy = np.array([[x_m, -_PUSH_HALF_M], [x_m, _PUSH_HALF_M]])
        moved = displacement_by_distance(before, world.all_cable_points(), path_xy)
        if not outcome.ok:
            log.warning("the benchmark push ended early: %s", outcome.message)
        # The idle scene with physics in every step (free space would skip it all).
        inner.free_space_clearance_m = 0.0
        t0 = time.perf_counter()
        backend.step(_IDLE_S)
        idle_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        backend.capture_image()
        capture_s = time.perf_counter() - t0
        # Again: pybullet's part of the picture is kept, only the cables are drawn.
        t0 = time.perf_counter()
        backend.capture_image()
        recapture_s = time.perf_counter() - t0
        log.info("push: %.2f s simulated in %.2f s; capture %.2f s", sim_s, wall_s, capture_s)
    finally:
        backend.close()
    return [
        ("cable links in the scene", float(world.n_links)),
        ("push: simulated time, s", sim_s),
        ("push: wall time, s", wall_s),
        ("push: real-time factor (simulated / wall)", sim_s / wall_s),
        ("push: of its simulated time, in free space (no physics), s", free_s),
        ("push: real-time factor of the physics steps alone", (sim_s - free_s) / wall_s),
        ("push: completed (1 yes, 0 no)", float(outcome.ok)),
        ("push: largest cable displacement within 3 cm of its path, mm", 1000 * moved[0]),
        ("push: largest cable displacement 3-10 cm from its path, mm", 1000 * moved[1]),
        ("push: largest cable displacement beyond 10 cm, mm", 1000 * moved[2]),
        ("idle scene, physics in every step: real-time factor", _IDLE_S / idle_s),
        ("capture_image 1920x1080, s", capture_s),
        ("capture_image again, no object moved (cables drawn anew), s", recapture_s),
    ]
