"""What the single-primitive benches share: a settled scene with the robot behind the gate,
the loop that runs one primitive at a time from the same start, the before-and-after picture
of one primitive, and the tables' number format.

The push bench (:mod:`app.tree.push_bench`) and the dilation bench
(:mod:`app.tree.dilation_bench`) run one primitive at a time from the same settled start
(:func:`run_one_at_a_time`): a :class:`BenchCell` is the closed-loop bench's scene for a seed
(no objects), laid out and settled again each time it is built, with the gated pybullet
backend and the camera's table projection the skills plan with; :class:`SceneStart` is what
the first image of it showed; a :class:`SinglePrimitive` says which plans a bench runs and
how it measures one. Scenes can run in worker processes (``workers``), each its own pybullet
world; the records come back in scene order.
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Generic, TypeVar

import cv2
import numpy as np

from app.errors import TraceError
from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import score_scene
from app.perception.pipeline import PerceptionResult, perceive
from app.progress import show_progress
from app.tree.episode_bench import TrialSpec, tier_and_cables, trial_specs
from app.tree.tree_config import TraceConfig

if TYPE_CHECKING:
    from app.sim.camera import Camera
    from app.sim.cell_config import CellConfig
    from skills.sequence import SkillPlan

log = logging.getLogger(__name__)

Plan = TypeVar("Plan")
Record = TypeVar("Record")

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


@dataclass(frozen=True)
class SceneStart:
    """A scene's first state, which every primitive of the bench starts from: its image, what
    perception found in it, its ground truth and the percent correct of that answer."""

    image: np.ndarray
    result: PerceptionResult
    truth: SceneGroundTruth
    percent: float


@dataclass(frozen=True)
class AfterPrimitive:
    """What one primitive did: how it ended, how far it moved the cables (mm: within 3 cm of its
    path, 3-10 cm, beyond), and the scene after it: image, perception, truth, percent correct."""

    ok: bool
    message: str
    moved_mm: tuple[float, float, float]
    image: np.ndarray
    result: PerceptionResult
    truth: SceneGroundTruth
    percent: float


def run_and_observe(
    cell: BenchCell, plan: SkillPlan, path_px: np.ndarray, config: TraceConfig
) -> AfterPrimitive:
    """Run the skill ``plan`` (one that planned) through the cell's backend to its end, then
    capture, trace and score the scene; displacements are measured from the primitive's path
    ``path_px`` (image pixels, mapped onto the table)."""
    from app.backends.sim_bench import displacement_by_distance
    from skills.sequence import execute_plan

    points0 = cell.world.all_cable_points()
    outcome = execute_plan(cell.backend, plan)
    points1 = cell.world.all_cable_points()
    on_table = np.array([cell.projection.pixel_to_table(q) for q in path_px])
    moved = displacement_by_distance(points0, points1, on_table)
    image = cell.backend.capture_image()
    result = perceive(image, config.step_perception)
    truth = cell.truth()
    percent = score_scene(truth, [c.path for c in result.cables]).percent_correct
    near, middle, far = (1000.0 * m for m in moved)
    return AfterPrimitive(
        outcome.ok, outcome.message, (near, middle, far), image, result, truth, percent
    )


class SinglePrimitive(ABC, Generic[Plan, Record]):
    """One bench's primitive: up to ``per_scene`` of a scene's first plans of ``plan_type``,
    in the order perception reports them; how it runs and measures one, and its picture.
    Subclasses are module-level (the bench's worker processes get them pickled) and hold the
    trace config and, for pictures, the output folder."""

    #: The kind of motion plan (of :attr:`PerceptionResult.plans`) this bench runs.
    plan_type: type

    def __init__(self, config: TraceConfig, picture_dir: Path | None, per_scene: int) -> None:
        self.config = config
        self.picture_dir = picture_dir
        self.per_scene = per_scene

    def choose(self, result: PerceptionResult) -> list[tuple[int, Plan]]:
        """The (point index, plan) pairs to run, in order."""
        plans = [(k, p) for k, p in enumerate(result.plans) if isinstance(p, self.plan_type)]
        return plans[: self.per_scene]

    @abstractmethod
    def run(
        self, cell: BenchCell, tier_key: str, k: int, plan: Plan, start: SceneStart, started: float
    ) -> tuple[Record, np.ndarray | None]:
        """Run ``plan`` in ``cell`` at the scene's ``start`` and measure it: its record and the
        image after it (None when the skill could not plan it). ``started``: wall clock."""

    @abstractmethod
    def picture(self, seed: int, k: int, plan: Plan, start: SceneStart, image: np.ndarray) -> None:
        """Write the picture of one primitive that ran into ``picture_dir``."""


def _scene_records(job: tuple[TrialSpec, SinglePrimitive]) -> list:
    """Every chosen primitive of one scene, each from the scene's first state (a worker)."""
    from app.sim.camera import Camera, load_camera_config
    from app.sim.cell_config import load_cell_config

    spec, primitive = job
    config = primitive.config
    cell_cfg, camera = load_cell_config(), Camera(load_camera_config())
    tier, n_cables = tier_and_cables(spec.tier_key)
    records = []
    cell = BenchCell(tier, spec.seed, n_cables, config, cell_cfg, camera)
    try:
        image0 = cell.backend.capture_image()
        result0 = perceive(image0, config.step_perception)
        gt0 = cell.truth()
        percent0 = score_scene(gt0, [c.path for c in result0.cables]).percent_correct
        start = SceneStart(image0, result0, gt0, percent0)
        for i, (k, plan) in enumerate(primitive.choose(result0)):
            started = time.perf_counter()
            if i > 0:  # the first finds the scene at its start; the others rebuild it
                cell.close()
                cell = BenchCell(tier, spec.seed, n_cables, config, cell_cfg, camera)
            record, image1 = primitive.run(cell, spec.tier_key, k, plan, start, started)
            if image1 is None:
                log.info(
                    "tier %s seed %d point %d: not planned (%s)",
                    spec.tier_key,
                    spec.seed,
                    k,
                    record.message,
                )
            elif primitive.picture_dir is not None:
                primitive.picture(spec.seed, k, plan, start, image1)
            records.append(record)
    finally:
        cell.close()
    return records


def run_one_at_a_time(
    tiers: Sequence[str],
    scenes_per_tier: int,
    seed: int,
    primitive: SinglePrimitive[Plan, Record],
    workers: int = 1,
) -> list[Record]:
    """For each of the closed-loop bench's scenes (no objects) of ``tiers``: trace its first
    image, then run every ``(point index, plan)`` that ``primitive`` chooses from that result,
    each in the scene laid out and settled again from its seed (the first finds it at its
    start), and draw its picture when ``primitive`` has a folder for them. Scenes run in
    ``workers`` processes; the records, in scene order, do not depend on their number."""
    specs = trial_specs(list(tiers), scenes_per_tier, "none", seed)
    jobs = [(spec, primitive) for spec in specs]
    records: list[Record] = []
    show_progress(0, len(specs), "scenes")
    if workers <= 1:
        for n, job in enumerate(jobs):
            records.extend(_scene_records(job))
            show_progress(n + 1, len(specs), "scenes")
    else:
        context = multiprocessing.get_context("spawn")
        with context.Pool(processes=workers) as pool:
            for n, scene in enumerate(pool.imap(_scene_records, jobs)):
                records.extend(scene)
                show_progress(n + 1, len(specs), "scenes")
    return records


def mean_or_none(values: Sequence[float]) -> float | None:
    """The mean, or None for no values."""
    return float(np.mean(values)) if len(values) else None


def tier_summary(
    records: Sequence[Any], tier: str, change_points: float
) -> tuple[list[Any], list[Any], dict[str, Any]]:
    """What every single-primitive bench reports of one tier, from records with the fields
    both benches' records have: the tier's records, those that ran (planned and scored after),
    and the shared row: how many ran and completed; the change in percent correct (mean,
    standard deviation, how many raised or lowered it by more than ``change_points``); the
    share after which perception still reports a point there; crossings before and after;
    mean displacements; wall seconds per primitive."""
    mine = [r for r in records if r.tier == tier]
    ran = [r for r in mine if r.planned and r.percent_after is not None]
    delta = [r.percent_after - r.percent_before for r in ran]
    moved = np.array([r.moved_mm for r in ran if r.moved_mm is not None]).reshape(-1, 3)
    row = {
        "planned": len(ran),
        "completed": sum(r.completed for r in ran),
        "change_mean": mean_or_none(delta),
        "change_std": float(np.std(delta)) if delta else None,
        "raised": sum(d > change_points for d in delta),
        "lowered": sum(d < -change_points for d in delta),
        "point_still_near": mean_or_none([float(bool(r.point_still_near)) for r in ran]),
        "crossings_before": mean_or_none([r.crossings_before for r in ran]),
        "crossings_after": mean_or_none(
            [r.crossings_after for r in ran if r.crossings_after is not None]
        ),
        "moved_mm": [float(v) for v in moved.mean(axis=0)] if len(moved) else None,
        "wall_s": mean_or_none([r.wall_s for r in mine]),
    }
    return mine, ran, row


def write_bench_json(
    path: Path,
    header: dict[str, Any],
    rows: Sequence[dict[str, Any]],
    records_key: str,
    records: Sequence[Any],
) -> None:
    """A bench's document: ``header`` (its arguments), the per-tier ``rows`` and every record
    (dataclasses) under ``records_key``; the folder is made."""
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {**header, "tiers": list(rows), records_key: [asdict(r) for r in records]}
    path.write_text(json.dumps(doc, indent=1))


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


def shared_cells(row: dict[str, Any]) -> tuple[str, str, str]:
    """The cells of a :func:`tier_summary` row both benches' tables show: the change in
    percent correct (mean ± standard deviation), the share with a point still near, and the
    displacements (mm, near / middle / far)."""
    change = fmt(row["change_mean"]) + (
        "" if row["change_std"] is None else f" ± {row['change_std']:.1f}"
    )
    near = "–" if row["point_still_near"] is None else f"{100 * row['point_still_near']:.0f}%"
    moved = " / ".join(f"{v:.0f}" for v in row["moved_mm"]) if row["moved_mm"] else "–"
    return change, near, moved


def fmt(value: float | None, digits: int = 1) -> str:
    """A table cell: the value to ``digits`` decimals, or a dash for none."""
    return "–" if value is None else f"{value:.{digits}f}"
