"""What the single-primitive benches share: a settled scene with the robot behind the gate,
the before-and-after picture of one primitive, and the tables' number format.

The push bench (:mod:`app.tree.push_bench`) and the dilation bench
(:mod:`app.tree.dilation_bench`) run one primitive at a time from the same settled start: a
:class:`BenchCell` is the closed-loop bench's scene for a seed (no objects), laid out and
settled again each time it is built, with the gated pybullet backend and the camera's table
projection the skills plan with.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from app.errors import TraceError
from app.evaluation.ground_truth import SceneGroundTruth
from app.tree.tree_config import TraceConfig

if TYPE_CHECKING:
    from app.sim.camera import Camera
    from app.sim.cell_config import CellConfig

#: A picture shows this many measured cable widths around the primitive's path.
PICTURE_MARGIN_WIDTHS = 12.0
#: The primitive's path on its picture (RGB).
_PATH_RGB = (0, 220, 255)


class BenchPictureError(TraceError):
    """A bench's picture cannot be written."""


class BenchCell:
    """One settled scene with the robot behind the gate, for one primitive (closed with
    :meth:`close`)."""

    def __init__(
        self,
        tier: int,
        seed: int,
        n_cables: int | None,
        config: TraceConfig,
        cell: CellConfig,
        camera: Camera,
    ) -> None:
        from app.backends.camera_projection import CameraTableProjection
        from app.backends.factory import make_backend
        from app.robot.kinematics import YumiKinematics
        from app.sim.sim_scene import settled_scene_world

        self.camera = camera
        self.world, _ = settled_scene_world(tier, seed, "none", cell, n_cables, robot=True)
        self.kin = YumiKinematics(config.robot)
        self.backend = make_backend(
            "pybullet",
            kin=self.kin,
            cfg=config.robot,
            world=self.world,
            camera=self.camera,
            render_seed=seed,
        )
        self.projection = CameraTableProjection(self.camera, cell.table.surface_z_m)
        self.tier, self.seed = tier, seed

    def truth(self) -> SceneGroundTruth:
        from app.sim.ground_truth import scene_ground_truth

        record = scene_ground_truth(self.world, self.camera, tier=self.tier, seed=self.seed)
        return SceneGroundTruth.from_dict(record, "the simulated scene")

    def close(self) -> None:
        self.backend.close()


def before_after_picture(
    before: np.ndarray, after: np.ndarray, path_px: np.ndarray, width_px: float
) -> np.ndarray:
    """Two RGB images of one size, cropped to ``PICTURE_MARGIN_WIDTHS`` widths around the
    primitive's path (clipped to the image) and set side by side with a white bar between
    them, the path drawn on both."""
    h, w = before.shape[:2]
    margin = PICTURE_MARGIN_WIDTHS * max(width_px, 1.0)
    x0, y0 = np.floor(np.asarray(path_px).min(axis=0) - margin).astype(int)
    x1, y1 = np.ceil(np.asarray(path_px).max(axis=0) + margin).astype(int)
    x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1 + 1), min(h, y1 + 1)
    points = np.round(np.asarray(path_px) - [x0, y0]).astype(np.int32).reshape(-1, 1, 2)
    thickness = max(1, round(width_px / 4))
    crops = []
    for image in (before, after):
        crop = np.ascontiguousarray(image[y0:y1, x0:x1, :3])
        cv2.polylines(crop, [points], False, _PATH_RGB, thickness, cv2.LINE_AA)
        crops.append(crop)
    bar = np.full((y1 - y0, 4, 3), 255, np.uint8)
    return np.hstack([crops[0], bar, crops[1]])


def write_picture(path: Path, rgb: np.ndarray) -> None:
    """Write an RGB picture (PNG by its suffix), making its folder."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BenchPictureError(f"{path}: cannot write the picture ({exc.strerror})") from exc
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise BenchPictureError(f"{path}: cannot write the picture")


def fmt(value: float | None, digits: int = 1) -> str:
    """A table cell: the value to ``digits`` decimals, or a dash for none."""
    return "–" if value is None else f"{value:.{digits}f}"
