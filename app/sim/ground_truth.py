"""The ground truth of a simulated scene (CONTRACTS.md §2), from the world's true state.

Each cable's path is the spline through its capsule chain's joints (the same curve the
renderer draws), projected by the calibrated camera, ordered from its first connector to its
second and resampled at most 2 px apart, hidden parts included. Hubs are the pixel boxes
around their projected corners; objects the convex hulls of their projected outlines.
Crossings are counted on the true paths by :func:`app.scenes.synthetic.count_crossings`.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.scenes.synthetic import count_crossings
from app.sim.camera import Camera
from app.sim.pybullet_quiet import p
from app.sim.world import SimObject, SimWorld, resample, smooth_centreline

PATH_STEP_PX = 1.9
"""Ground-truth paths are resampled at this step (<= 2 px after rounding to 0.01 px)."""
_SPLINE_STEP_M = 0.0005
_CYLINDER_SIDES = 48


def _box_corners(centre: np.ndarray, rot: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(8, 3) corners of a box."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return centre + (signs * half) @ rot.T


def _object_outline(world: SimWorld, obj: SimObject) -> np.ndarray:
    """Points on an object's surface whose projections bound its silhouette."""
    centre, rot = world.object_pose(obj)
    sx, sy = obj.spec.size_xy_m
    h = obj.spec.height_m
    if obj.spec.kind == "box":
        return _box_corners(centre, rot, np.array([sx / 2, sy / 2, h / 2]))
    a = np.linspace(0.0, 2.0 * np.pi, _CYLINDER_SIDES, endpoint=False)
    ring = np.column_stack([np.cos(a) * sx / 2, np.sin(a) * sx / 2, np.zeros_like(a)])
    local = np.vstack([ring + [0, 0, -h / 2], ring + [0, 0, h / 2]])
    return centre + local @ rot.T


def true_paths(world: SimWorld, camera: Camera) -> list[np.ndarray]:
    """Every cable's true centreline in pixels, <= 2 px apart, first connector first."""
    paths = []
    for joints in world.all_cable_points():
        uv, _ = camera.project(smooth_centreline(joints, _SPLINE_STEP_M))
        paths.append(np.round(resample(uv, PATH_STEP_PX), 2))
    return paths


def scene_ground_truth(world: SimWorld, camera: Camera, tier: int | None, seed: int | None) -> dict:
    """The CONTRACTS.md §2 record of the world's current state, seen by ``camera``."""
    cell = world.cell
    plane_depth = float(
        camera.to_camera([[*cell.workspace.centre_xy, cell.table.surface_z_m]])[0, 2]
    )
    px_per_m = camera.px_per_m(plane_depth)
    cable_width_px = cell.cable.diameter_m * px_per_m
    paths = true_paths(world, camera)
    crossings, tangential, _ = count_crossings(paths, cable_width_px=cable_width_px)
    cables = [
        {
            "id": k,
            "path": path.tolist(),
            "connectors": [path[0].tolist(), path[-1].tolist()],
            "length_px": round(float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))), 2),
        }
        for k, path in enumerate(paths)
    ]
    hubs = []
    half = np.array([cell.hubs.along_m, cell.hubs.across_m, cell.hubs.height_m]) / 2
    for _, body in world.hubs:
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
        rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        uv, _ = camera.project(_box_corners(np.array(pos), rot, half))
        x0, y0 = uv.min(axis=0)
        x1, y1 = uv.max(axis=0)
        hubs.append([round(float(v), 2) for v in (x0, y0, x1, y1)])
    objects = []
    for obj in world.objects:
        uv, _ = camera.project(_object_outline(world, obj))
        hull = cv2.convexHull(uv.astype(np.float32)).reshape(-1, 2)
        objects.append({"kind": obj.spec.kind, "polygon": np.round(hull, 2).tolist()})
    return {
        "width": camera.width,
        "height": camera.height,
        "px_per_cm": round(px_per_m / 100.0, 4),
        "cable_width_px": round(cable_width_px, 3),
        "cables": cables,
        "hubs": hubs,
        "objects": objects,
        "crossings": int(crossings),
        "tangential_crossings": int(tangential),
        "tier": tier,
        "seed": seed,
    }
