"""``python run.py bench-dilation``: what one Cluster Dilation does to a scene, one by one.

The dilation's counterpart of :mod:`app.tree.push_bench`: for each seeded scene of the chosen
tiers (the closed-loop bench's scenes for the same seed, the simulated cell with the robot, no
objects) the first image is traced once; then each of its cluster points that has a dilation
plan (up to ``dilations_per_scene`` of them, in the order perception reports them) is dilated
on its own, from the same settled start (:class:`app.tree.bench_cell.BenchCell`): the skill
plans the Cluster Dilation at p*, the gated pybullet backend runs it, and the scene is
captured, traced and scored again. Per dilation, at p* (the point the gripper opened at),
from the true centrelines (the simulator's state is read for these and for the score only):

- the clearance: the distance from p* to the nearest cable, in cable widths;
- the free share: how much of the disc of ``REACH_WIDTHS`` widths around p* (about as far
  as the open fingers reach) lies farther than one width from every cable;
- the cables within that disc: how many distinct cables pass through it (the cluster's
  density there);
- the change in percent correct of the whole scene (CONTRACTS.md §3), whether perception
  still reports a cluster point within ``POINT_NEAR_WIDTHS`` measured widths of the cluster's
  divergence point, the scene's crossings, and how far the cables moved near p* and away.

A dilation that spreads the cluster raises the clearance and the free share and lowers the
count. Two configs (``--robot-config`` with another ``skills.dilation_turn_rad``, say) on the
same seed dilate the same points from the same states as long as the perception settings
agree, so their records compare one by one. The records go to ``dilation_bench.json``; the
printed table has one row per tier; ``pictures`` writes ``dilation_<seed>_<point>.png``, the
image around p* before and after, side by side, the
rim of the measured disc drawn on both.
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
from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import resample_polyline
from app.perception.dilation_plan import DilationPlan
from app.perception.divergence import DivergenceKind
from app.perception.pipeline import PerceptionResult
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

#: The disc around p* that the measures read: about the open fingers' reach (25 mm a finger,
#: about 6 widths of a 4 mm cable, and the fingers' own width), in cable widths.
REACH_WIDTHS = 8.0
#: A cluster point within this many measured widths of the dilated one is still there.
POINT_NEAR_WIDTHS = 4.0
#: A dilation changed the percent correct when it moved it by more than this many points.
CHANGE_POINTS = 1.0


class DilationBenchError(TraceError):
    """The dilation bench cannot run as asked."""


@dataclass(frozen=True)
class DilationRecord:
    """One dilation of the bench (``planned`` False: the skill could not plan it, ``message``
    says why; the after fields are then None)."""

    tier: str
    seed: int
    point: int  # the cluster point's index in the scene's first result
    xy: tuple[float, float]  # p*, image pixels
    planned: bool
    completed: bool
    message: str
    percent_before: float
    clearance_before_widths: float
    free_share_before: float
    cables_within_before: int
    crossings_before: int
    wall_s: float
    # after the dilation (None when it was not planned)
    percent_after: float | None = None
    clearance_after_widths: float | None = None
    free_share_after: float | None = None
    cables_within_after: int | None = None
    point_still_near: bool | None = None
    crossings_after: int | None = None
    moved_mm: tuple[float, float, float] | None = None  # within 3 cm of p*, 3-10 cm, beyond


class TrueCables:
    """A scene's true centrelines, resampled once, for the measures at p*."""

    def __init__(self, gt: SceneGroundTruth) -> None:
        self.width_px = gt.cable_width_px
        self.lines = [resample_polyline(c.path) for c in gt.cables if len(c.path)]

    def _nearest(self, xy: Sequence[float]) -> list[float]:
        """Each cable's distance to ``xy`` (px)."""
        centre = np.asarray(xy, np.float64)
        return [float(np.min(np.linalg.norm(p - centre, axis=1))) for p in self.lines]

    def clearance_widths(self, xy: Sequence[float]) -> float:
        """Distance from ``xy`` to the nearest centreline, in cable widths (inf: no cable)."""
        return min(self._nearest(xy), default=float("inf")) / self.width_px

    def free_share(self, xy: Sequence[float], radius_widths: float) -> float:
        """The share of the disc of ``radius_widths`` cable widths around ``xy`` that lies
        farther than one width from every centreline (on a one-pixel grid)."""
        if not self.lines:
            return 1.0
        w = self.width_px
        r = radius_widths * w
        n = int(np.ceil(r))
        grid = np.mgrid[-n : n + 1, -n : n + 1].reshape(2, -1).T.astype(np.float64)
        disc = grid[np.hypot(grid[:, 0], grid[:, 1]) <= r] + np.asarray(xy, np.float64)
        distance, _ = cKDTree(np.vstack(self.lines)).query(disc)
        return float(np.count_nonzero(distance > w)) / len(disc)

    def cables_within(self, xy: Sequence[float], radius_widths: float) -> int:
        """How many distinct cables pass within ``radius_widths`` widths of ``xy``."""
        r = radius_widths * self.width_px
        return sum(d <= r for d in self._nearest(xy))


def reach_circle(xy: Sequence[float], gt: SceneGroundTruth) -> np.ndarray:
    """The rim of the disc the measures read around ``xy`` (a closed polyline, pixels)."""
    r = REACH_WIDTHS * gt.cable_width_px
    a = np.linspace(0.0, 2.0 * np.pi, 65)
    return np.column_stack([xy[0] + r * np.cos(a), xy[1] + r * np.sin(a)])


def cluster_still_near(result: PerceptionResult, xy: Sequence[float]) -> bool:
    """Whether ``result`` has a cluster point within ``POINT_NEAR_WIDTHS`` measured widths of
    ``xy``."""
    reach = POINT_NEAR_WIDTHS * max(result.cable_width_px, 1.0)
    return any(
        d.kind is DivergenceKind.CLUSTER and np.hypot(d.xy[0] - xy[0], d.xy[1] - xy[1]) <= reach
        for d in result.divergence_points
    )


def _clearance_change(r: DilationRecord) -> float:
    """How much farther the nearest cable lies from p* after the dilation (widths; 0 when it
    did not run)."""
    if r.clearance_after_widths is None:
        return 0.0
    return r.clearance_after_widths - r.clearance_before_widths


def summarise(
    records: Sequence[DilationRecord], tiers: Sequence[str], scenes_per_tier: int
) -> list[dict[str, Any]]:
    """One row per tier: the scenes benched and those with a cluster point to dilate;
    dilations tried, planned and completed; the change in percent correct
    (mean, standard deviation, how many raised or lowered it by more than ``CHANGE_POINTS``);
    the clearance, the free share and the cables within reach, before and after (means over
    the dilations that ran), and how many left p* clearer or less clear; the share after which
    a cluster point is still near; mean displacements; wall seconds per dilation."""
    rows = []
    for tier in tiers:
        mine, ran, shared = tier_summary(records, tier, CHANGE_POINTS)

        def after(name: str, ran: Sequence[DilationRecord] = ran) -> float | None:
            return mean_or_none([v for r in ran if (v := getattr(r, name)) is not None])

        rows.append(
            {
                "tier": tier,
                "scenes": scenes_per_tier,
                "scenes_with_dilations": len({r.seed for r in mine}),
                "dilations": len(mine),
                **shared,
                "clearer": sum(_clearance_change(r) > 0 for r in ran),
                "less_clear": sum(_clearance_change(r) < 0 for r in ran),
                "clearance_before": mean_or_none([r.clearance_before_widths for r in ran]),
                "clearance_after": after("clearance_after_widths"),
                "free_share_before": mean_or_none([r.free_share_before for r in ran]),
                "free_share_after": after("free_share_after"),
                "cables_within_before": mean_or_none([r.cables_within_before for r in ran]),
                "cables_within_after": after("cables_within_after"),
            }
        )
    return rows


def dilation_bench_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The summary rows as a Markdown table."""
    cols = [
        "tier",
        "scenes (with a cluster point)",
        "dilations planned / tried",
        "completed",
        "change in % correct",
        "raised / lowered",
        "clearance at p*, widths: before → after (clearer / less clear)",
        "free share within reach: before → after",
        "cables within reach: before → after",
        "cluster point still near",
        "crossings: before → after",
        "moved mm: <3 / 3-10 / >10 cm",
        "wall s/dilation",
    ]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join(["---"] + ["---:"] * 12) + "|"]
    for r in rows:
        change, near, moved = shared_cells(r)
        cells = [
            r["tier"],
            f"{r['scenes']} ({r['scenes_with_dilations']})",
            f"{r['planned']} / {r['dilations']}",
            str(r["completed"]),
            change,
            f"{r['raised']} / {r['lowered']}",
            f"{fmt(r['clearance_before'])} → {fmt(r['clearance_after'])} "
            f"({r['clearer']} / {r['less_clear']})",
            f"{fmt(r['free_share_before'], 2)} → {fmt(r['free_share_after'], 2)}",
            f"{fmt(r['cables_within_before'])} → {fmt(r['cables_within_after'])}",
            near,
            f"{fmt(r['crossings_before'])} → {fmt(r['crossings_after'])}",
            moved,
            fmt(r["wall_s"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


class _Dilations(SinglePrimitive[DilationPlan, DilationRecord]):
    """The dilation bench's primitive: a scene's dilation plans."""

    plan_type = DilationPlan

    def run(
        self,
        cell: BenchCell,
        tier_key: str,
        k: int,
        plan: DilationPlan,
        start: SceneStart,
        started: float,
    ) -> tuple[DilationRecord, np.ndarray | None]:
        """Dilate ``plan`` in ``cell`` (at the scene's ``start``) and measure it at p*. Also
        the image after the dilation (None: not planned)."""
        from skills.cluster_dilation import ClusterDilation

        gt0, percent0 = start.truth, start.percent
        xy = plan.point_xy
        before = TrueCables(gt0)
        common = dict(
            tier=tier_key,
            seed=cell.seed,
            point=k,
            xy=xy,
            percent_before=percent0,
            clearance_before_widths=before.clearance_widths(xy),
            free_share_before=before.free_share(xy, REACH_WIDTHS),
            cables_within_before=before.cables_within(xy, REACH_WIDTHS),
            crossings_before=gt0.crossings,
        )
        skill = ClusterDilation(cell.kin, self.config.robot).plan(plan, cell.projection)
        if not skill.ok:
            return DilationRecord(
                **common,
                planned=False,
                completed=False,
                message=skill.outcome.message,
                wall_s=time.perf_counter() - started,
            ), None
        after = run_and_observe(cell, skill, np.array([xy, xy]), self.config)
        cables_after = TrueCables(after.truth)
        clearance_after = cables_after.clearance_widths(xy)
        log.info(
            "tier %s seed %d point %d: clearance %.1f -> %.1f widths",
            tier_key,
            cell.seed,
            k,
            common["clearance_before_widths"],
            clearance_after,
        )
        return DilationRecord(
            **common,
            planned=True,
            completed=after.ok,
            message=after.message,
            percent_after=after.percent,
            clearance_after_widths=clearance_after,
            free_share_after=cables_after.free_share(xy, REACH_WIDTHS),
            cables_within_after=cables_after.cables_within(xy, REACH_WIDTHS),
            point_still_near=cluster_still_near(after.result, plan.center_xy),
            crossings_after=after.truth.crossings,
            moved_mm=after.moved_mm,
            wall_s=time.perf_counter() - started,
        ), after.image

    def picture(
        self, seed: int, k: int, plan: DilationPlan, start: SceneStart, image: np.ndarray
    ) -> None:
        assert self.picture_dir is not None
        rim = reach_circle(plan.point_xy, start.truth)
        write_picture(
            self.picture_dir / f"dilation_{seed}_{k}.png",
            before_after_picture(start.image, image, rim, start.result.cable_width_px),
        )


def run_dilation_bench(
    tiers: Sequence[str],
    scenes_per_tier: int,
    dilations_per_scene: int,
    seed: int,
    config: TraceConfig,
    out_dir: Path | None = None,
    pictures: bool = False,
    workers: int = 1,
) -> tuple[list[DilationRecord], list[dict[str, Any]]]:
    """Run the bench (module docstring) with scenes in ``workers`` processes; the records and
    the per-tier summary, also written to ``out_dir / "dilation_bench.json"`` when given (and
    with ``pictures``, each planned dilation's picture there)."""
    if dilations_per_scene < 1:
        raise DilationBenchError(f"--dilations must be at least 1, got {dilations_per_scene}")
    if pictures and out_dir is None:
        raise DilationBenchError("pictures need an output folder")

    primitive = _Dilations(config, out_dir if pictures else None, dilations_per_scene)
    records = run_one_at_a_time(tiers, scenes_per_tier, seed, primitive, workers)
    rows = summarise(records, tiers, scenes_per_tier)
    if out_dir is not None:
        header = {
            "seed": seed,
            "scenes_per_tier": scenes_per_tier,
            "dilations_per_scene": dilations_per_scene,
        }
        write_bench_json(out_dir / "dilation_bench.json", header, rows, "dilations", records)
    return records, rows
