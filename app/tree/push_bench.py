"""``python run.py bench-push``: what one Divergence Push does to a scene, push by push.

The closed-loop bench (:mod:`app.tree.episode_bench`) measures whole episodes, where every
primitive starts from wherever the one before left the cables, and one push can move the
answer by 30 points either way: two settings compare only over many episodes. This bench
starts every push from the same state instead. For each seeded scene of the chosen tiers (the
simulated cell with the robot, no objects, the closed-loop bench's scenes for the same seed)
the first image is traced once; then each of its tangential divergence points that has a push
plan (up to ``pushes_per_scene`` of them, in the order perception reports them) is pushed on
its own: the scene is laid out and settled again from its seed (the same start; the first
push uses the scene as it is), the Divergence Push is planned by the skill and run through
the gated pybullet backend, and the scene is captured, traced and scored again. Per push:

- the change in percent correct of the whole scene (CONTRACTS.md §3): what the tree gains or
  loses by the push;
- how long the two true cables nearest the point lie side by side (centrelines within
  ``SIDE_BY_SIDE_WIDTHS`` cable widths of each other) within ``LOCAL_WIDTHS`` widths of the
  push's path, before and after: a push that parts them shortens it (the simulator's state
  is read for this and for the score only);
- whether perception still reports a divergence point within ``POINT_NEAR_WIDTHS`` measured
  widths of the push's path (what the tree would see);
- whether the pushed point marks a departure (issue 3's catch: it lies within
  ``CATCH_WIDTHS`` widths of where one of the first image's traces left its true cable), so
  that pushes at points that mark a real mistake and at false points compare apart;
- the scene's crossings and tangential crossings (of the true centrelines), before and after:
  whether the push left the scene simpler or harder for the next image;
- the cables' largest displacement near the push's path, farther, and far away
  (:func:`app.backends.sim_bench.displacement_by_distance`).

Two configs (``--config``, ``--robot-config``) run on the same seed push the same points from
the same states as long as the divergence settings agree, so their records compare push by
push. The records go to ``push_bench.json``; the printed table has one row per tier. With
``pictures``, each planned push also leaves ``push_<seed>_<point>.png``: the camera image
around the push before and after it, side by side, the push's path drawn on both
(:func:`app.tree.bench_cell.before_after_picture`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from app.errors import TraceError
from app.evaluation.divergence_score import CATCH_WIDTHS, departures
from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import resample_polyline
from app.perception.pipeline import PerceptionResult
from app.perception.push_plan import PushPlan
from app.tree.bench_cell import (
    BenchCell,
    SceneStart,
    SinglePrimitive,
    before_after_picture,
    fmt,
    mean_or_none,
    run_and_observe,
    run_one_at_a_time,
    shared_cells,
    tier_summary,
    write_bench_json,
    write_picture,
)
from app.tree.tree_config import TraceConfig

log = logging.getLogger(__name__)

#: Two true centrelines closer than this many cable widths lie side by side (or on each other).
SIDE_BY_SIDE_WIDTHS = 1.5
#: The side-by-side length is measured within this many cable widths of the push's path.
LOCAL_WIDTHS = 10.0
#: A divergence point within this many measured widths of the push's path is still there.
POINT_NEAR_WIDTHS = 4.0
#: A push changed the percent correct when it moved it by more than this many points.
CHANGE_POINTS = 1.0


class PushBenchError(TraceError):
    """The push bench cannot run as asked."""


@dataclass(frozen=True)
class PushRecord:
    """One push of the bench (``planned`` False: the skill could not plan it, ``message``
    says why; the after-push fields are then None)."""

    tier: str
    seed: int
    point: int  # the divergence point's index in the scene's first result
    xy: tuple[float, float]
    planned: bool
    completed: bool
    message: str
    percent_before: float
    side_by_side_before_widths: float
    crossings_before: int
    tangential_before: int
    wall_s: float
    # the pushed point lies within CATCH_WIDTHS widths of a departure of the first image's
    # traces (issue 3's catch; False for a false point)
    marks_departure: bool = False
    # after the push (None when it was not planned)
    percent_after: float | None = None
    side_by_side_after_widths: float | None = None
    point_still_near: bool | None = None
    crossings_after: int | None = None
    tangential_after: int | None = None
    moved_mm: tuple[float, float, float] | None = None  # within 3 cm of the path, 3-10 cm, beyond


def _distance_to_path(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Each point's distance to the dense polyline ``path`` (its nearest vertex)."""
    if len(points) == 0:
        return np.zeros(0)
    return cKDTree(np.asarray(path, np.float64)).query(points)[0]


def nearest_two_cables(gt: SceneGroundTruth, xy: Sequence[float]) -> tuple[int, int] | None:
    """The indices of the two true cables that pass nearest ``xy`` (None with fewer than two)."""
    if len(gt.cables) < 2:
        return None
    d = [float(np.min(np.linalg.norm(c.path - np.asarray(xy), axis=1))) for c in gt.cables]
    first, second = np.argsort(d)[:2]
    return int(first), int(second)


def side_by_side_widths(
    gt: SceneGroundTruth, pair: tuple[int, int], push_path_px: np.ndarray
) -> float:
    """How long (in cable widths) the true cables ``pair`` lie within ``SIDE_BY_SIDE_WIDTHS``
    widths of each other inside ``LOCAL_WIDTHS`` widths of ``push_path_px``: the mean of the
    two ways round."""
    w = gt.cable_width_px
    a, b = (resample_polyline(gt.cables[k].path) for k in pair)
    lengths = []
    for one, other in ((a, b), (b, a)):
        if len(one) < 2 or len(other) < 2:
            lengths.append(0.0)
            continue
        step = float(np.linalg.norm(np.diff(one, axis=0), axis=1).mean())
        local = _distance_to_path(one, push_path_px) <= LOCAL_WIDTHS * w
        close = cKDTree(other).query(one)[0] <= SIDE_BY_SIDE_WIDTHS * w
        lengths.append(float(np.count_nonzero(local & close)) * step / w)
    return float(np.mean(lengths))


def marks_a_departure(gt: SceneGroundTruth, result: PerceptionResult, k: int) -> bool:
    """Whether divergence point ``k`` of ``result`` lies within ``CATCH_WIDTHS`` widths of
    where one of its traces left its true cable
    (:func:`app.evaluation.divergence_score.departures`)."""
    xy = np.asarray(result.divergence_points[k].xy, np.float64)
    reach = CATCH_WIDTHS * gt.cable_width_px
    return any(float(np.linalg.norm(d.point - xy)) <= reach for d in departures(gt, result))


def point_still_near(result: PerceptionResult, push_path_px: np.ndarray) -> bool:
    """Whether ``result`` has a divergence point within ``POINT_NEAR_WIDTHS`` of the path."""
    points = np.array([d.xy for d in result.divergence_points], np.float64).reshape(-1, 2)
    reach = POINT_NEAR_WIDTHS * max(result.cable_width_px, 1.0)
    return bool(len(points)) and bool(np.any(_distance_to_path(points, push_path_px) <= reach))


def summarise(records: Sequence[PushRecord], tiers: Sequence[str]) -> list[dict[str, Any]]:
    """One row per tier: pushes tried, planned and completed; the change in percent correct
    (mean, standard deviation, and how many pushes raised or lowered it by more than
    ``CHANGE_POINTS``); side-by-side length before and after; the share of pushes after which
    a point is still near; the scene's crossings and tangential crossings before and after;
    mean displacements; wall seconds per push (:func:`app.tree.bench_cell.tier_summary`); and
    the change in percent correct of the pushes at points that mark a departure and at false
    points, each with its count."""
    rows = []
    for tier in tiers:
        mine, ran, shared = tier_summary(records, tier, CHANGE_POINTS)
        rows.append(
            {
                "tier": tier,
                "scenes": len({r.seed for r in mine}),
                "pushes": len(mine),
                **shared,
                "side_by_side_before": mean_or_none([r.side_by_side_before_widths for r in ran]),
                "side_by_side_after": mean_or_none(
                    [
                        r.side_by_side_after_widths
                        for r in ran
                        if r.side_by_side_after_widths is not None
                    ]
                ),
                "tangential_before": mean_or_none([r.tangential_before for r in ran]),
                "tangential_after": mean_or_none(
                    [r.tangential_after for r in ran if r.tangential_after is not None]
                ),
                **_change_by_mark(ran),
            }
        )
    return rows


def _change_by_mark(ran: Sequence[PushRecord]) -> dict[str, Any]:
    """The mean change in percent correct of the pushes that ran, at points that mark a
    departure and at false points, and how many of each."""
    out: dict[str, Any] = {}
    for key, marked in (("at_departure", True), ("at_false_point", False)):
        mine = [r for r in ran if r.marks_departure is marked and r.percent_after is not None]
        out[f"change_{key}"] = mean_or_none([r.percent_after - r.percent_before for r in mine])
        out[f"pushes_{key}"] = len(mine)
    return out


def push_bench_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The summary rows as a Markdown table."""
    cols = [
        "tier",
        "scenes",
        "pushes planned / tried",
        "completed",
        "change in % correct",
        "raised / lowered",
        "side by side, widths: before → after",
        "point still near",
        "crossings (tangential): before → after",
        "moved mm: <3 / 3-10 / >10 cm",
        "change at points that mark a departure (pushes) / at false points (pushes)",
        "wall s/push",
    ]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join(["---"] + ["---:"] * 11) + "|"]
    for r in rows:
        change, near, moved = shared_cells(r)
        cells = [
            r["tier"],
            str(r["scenes"]),
            f"{r['planned']} / {r['pushes']}",
            str(r["completed"]),
            change,
            f"{r['raised']} / {r['lowered']}",
            f"{fmt(r['side_by_side_before'])} → {fmt(r['side_by_side_after'])}",
            near,
            f"{fmt(r['crossings_before'])} ({fmt(r['tangential_before'])}) → "
            f"{fmt(r['crossings_after'])} ({fmt(r['tangential_after'])})",
            moved,
            f"{fmt(r['change_at_departure'])} ({r['pushes_at_departure']}) / "
            f"{fmt(r['change_at_false_point'])} ({r['pushes_at_false_point']})",
            fmt(r["wall_s"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


class _Pushes(SinglePrimitive[PushPlan, PushRecord]):
    """The push bench's primitive: a scene's push plans."""

    plan_type = PushPlan

    def run(
        self,
        cell: BenchCell,
        tier_key: str,
        k: int,
        plan: PushPlan,
        start: SceneStart,
        started: float,
    ) -> tuple[PushRecord, np.ndarray | None]:
        """Push ``plan`` in ``cell`` (at the scene's ``start``) and measure it. Also the image
        after the push (None: not planned)."""
        from skills.divergence_push import DivergencePush

        gt0, percent0 = start.truth, start.percent
        path = np.asarray(plan.path, np.float64)
        pair = nearest_two_cables(gt0, plan.through_xy)
        common = dict(
            tier=tier_key,
            seed=cell.seed,
            point=k,
            xy=plan.through_xy,
            percent_before=percent0,
            side_by_side_before_widths=side_by_side_widths(gt0, pair, path) if pair else 0.0,
            crossings_before=gt0.crossings,
            tangential_before=gt0.tangential_crossings,
            marks_departure=marks_a_departure(gt0, start.result, k),
        )
        skill = DivergencePush(cell.kin, self.config.robot).plan(plan, cell.projection)
        if not skill.ok:
            return PushRecord(
                **common,
                planned=False,
                completed=False,
                message=skill.outcome.message,
                wall_s=time.perf_counter() - started,
            ), None
        after = run_and_observe(cell, skill, path, self.config)
        log.info(
            "tier %s seed %d point %d: %.1f -> %.1f%%",
            tier_key,
            cell.seed,
            k,
            percent0,
            after.percent,
        )
        return PushRecord(
            **common,
            planned=True,
            completed=after.ok,
            message=after.message,
            percent_after=after.percent,
            side_by_side_after_widths=side_by_side_widths(after.truth, pair, path) if pair else 0.0,
            point_still_near=point_still_near(after.result, path),
            crossings_after=after.truth.crossings,
            tangential_after=after.truth.tangential_crossings,
            moved_mm=after.moved_mm,
            wall_s=time.perf_counter() - started,
        ), after.image

    def picture(
        self, seed: int, k: int, plan: PushPlan, start: SceneStart, image: np.ndarray
    ) -> None:
        assert self.picture_dir is not None
        write_picture(
            self.picture_dir / f"push_{seed}_{k}.png",
            before_after_picture(start.image, image, plan.path, start.result.cable_width_px),
        )


def run_push_bench(
    tiers: Sequence[str],
    scenes_per_tier: int,
    pushes_per_scene: int,
    seed: int,
    config: TraceConfig,
    out_dir: Path | None = None,
    pictures: bool = False,
    workers: int = 1,
) -> tuple[list[PushRecord], list[dict[str, Any]]]:
    """Run the bench (module docstring) with scenes in ``workers`` processes; the records and
    the per-tier summary, also written to ``out_dir / "push_bench.json"`` when given (and with
    ``pictures``, each planned push's picture there)."""
    if pushes_per_scene < 1:
        raise PushBenchError(f"--pushes must be at least 1, got {pushes_per_scene}")
    if pictures and out_dir is None:
        raise PushBenchError("pictures need an output folder")

    primitive = _Pushes(config, out_dir if pictures else None, pushes_per_scene)
    records = run_one_at_a_time(tiers, scenes_per_tier, seed, primitive, workers)
    rows = summarise(records, tiers)
    if out_dir is not None:
        header = {
            "seed": seed,
            "scenes_per_tier": scenes_per_tier,
            "pushes_per_scene": pushes_per_scene,
        }
        write_bench_json(out_dir / "push_bench.json", header, rows, "pushes", records)
    return records, rows
