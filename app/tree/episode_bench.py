"""``python run.py bench``: seeded closed-loop episodes per tier, measured like the paper.

Each trial is one episode in the simulated cell (:func:`app.tree.sim_episode.run_sim_episode`)
on the scene of its seed: ``seed * 100_003 + tier_index * 1_000 + k`` for the k-th trial of a
tier, so that a tier's scenes are the same whatever other tiers are run. Tiers are ``1``..``4``
and the stress tiers ``stress6`` and ``stress8`` (tier-4 statistics with 6 or 8 cables and
four hubs). Trials run in ``workers`` processes; the results do not depend on their number.
With one, each trial traces its pictures' redraws side by side (perception's
``redraws.workers``); with more, each trial traces them one after another (a pool's worker
starts no draw pool of its own, :class:`app.perception.draw_pool.DrawPool`).

Per tier it reports (CONTRACTS.md §4): the mean percent correct before the first primitive
(initial) and at the end (final) with their standard deviations, the mean of each trial's
best step (the highest percent correct any of its steps reached: what the tree lost by not
stopping there, which it cannot know from the image), the trials with every cable correct,
primitives per trial by type, the scenes' crossings and tangential crossings, perception time
per cable, wall time per episode, the trials that ended resolved and, of those, the ones
with a resolved pair that is not one true cable (:mod:`app.evaluation.resolved_pairs`), the
trials that ended because the traces explained the picture, and the trials that failed (an
error, or an episode ended by a fault). ``--baseline one-way`` runs the same scenes with the
ablation's baseline (:mod:`app.perception.one_way`).
``bench.json``, ``bench.md``, ``bench.png`` and every trial's figures (``trials.json``) go to
the output folder.
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import TraceError
from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.resolved_pairs import resolved_pairs_right
from app.output.bench_chart import bench_markdown, write_bench_chart
from app.perception.pipeline import PerceptionResult
from app.perception.types import StopReason
from app.progress import show_progress
from app.tree.episode_state import EndReason, Primitive

log = logging.getLogger(__name__)

#: How much of each refusal's reason a trial's record keeps (a gate's reasons for every arm
#: and yaw can run to thousands of characters; the first clause says which kind it is).
_REASON_CHARS = 200

STRESS_TIERS = {"stress6": 6, "stress8": 8}


class BenchError(TraceError):
    """A bench request that cannot be run (an unknown tier, no trials)."""


@dataclass(frozen=True)
class TrialSpec:
    tier_key: str
    tier: int
    n_cables: int | None
    seed: int
    clutter: str
    config_paths: tuple[str | None, str | None, str | None]
    method: str = "trace"


def parse_tiers(text: str) -> list[str]:
    """``"1,2,3,4,stress6"`` -> the tier keys, checked."""
    keys = [t.strip() for t in text.split(",") if t.strip()]
    if not keys:
        raise BenchError("no tier given")
    for key in keys:
        if key not in ("1", "2", "3", "4") and key not in STRESS_TIERS:
            raise BenchError(f"unknown tier {key!r}: tiers are 1, 2, 3, 4, stress6, stress8")
    return keys


def tier_and_cables(key: str) -> tuple[int, int | None]:
    """A tier key's scene tier and cable count (None: the tier's own): ``"stress6"`` is tier
    4's statistics with 6 cables."""
    return (4, STRESS_TIERS[key]) if key in STRESS_TIERS else (int(key), None)


def trial_specs(
    tiers: list[str],
    per_tier: int,
    clutter: str,
    seed: int,
    config_paths: tuple[str | None, str | None, str | None] = (None, None, None),
    method: str = "trace",
) -> list[TrialSpec]:
    """Every trial of the bench, tier by tier (see the module docstring for the seeds)."""
    if per_tier < 1:
        raise BenchError(f"--per-tier must be at least 1, got {per_tier}")
    specs = []
    for key in tiers:
        tier, n_cables = tier_and_cables(key)
        tier_index = tier if key not in STRESS_TIERS else 4 + STRESS_TIERS[key]
        for k in range(per_tier):
            scene_seed = seed * 100_003 + tier_index * 1_000 + k
            specs.append(TrialSpec(key, tier, n_cables, scene_seed, clutter, config_paths, method))
    return specs


def run_trial(spec: TrialSpec) -> dict[str, Any]:
    """One episode's figures; a trial that raises is reported failed with its message."""
    from app.tree.sim_episode import SimEpisodeSpec, run_sim_episode
    from app.tree.tree_config import load_trace_config

    started = time.perf_counter()
    row: dict[str, Any] = {"tier": spec.tier_key, "seed": spec.seed}
    try:
        config = replace(load_trace_config(*spec.config_paths), method=spec.method)
        episode = run_sim_episode(
            SimEpisodeSpec(spec.tier, spec.seed, spec.clutter, spec.n_cables), config
        )
    except Exception as exc:  # one broken trial must not end the bench
        log.warning("tier %s seed %d failed: %s", spec.tier_key, spec.seed, exc)
        row.update(failed=True, message=f"{type(exc).__name__}: {exc}")
        row["wall_s"] = time.perf_counter() - started
        return row
    result = episode.result
    # The connectors' true cables, from the first image's truth: cable ends sit in the hubs.
    truth = SceneGroundTruth.from_dict(episode.truth, "the simulated scene")
    pairs_right = [resolved_pairs_right(truth, s.result) for s in result.steps]
    per_cable = [s.result.timing_s["total"] / max(1, episode.scene["cables"]) for s in result.steps]
    row.update(
        failed=result.end.reason is EndReason.FAULT,
        message=result.end.message,
        ended=result.end.reason.value,
        initial=result.initial_percent,
        final=result.final_percent,
        all_correct=bool(result.all_correct),
        primitives=result.primitives(),
        both_arms_steps=result.both_arms_steps(),
        crossings=episode.scene["crossings"],
        tangential=episode.scene["tangential_crossings"],
        perception_s_per_cable=float(np.mean(per_cable)) if per_cable else None,
        wall_s=result.wall_s,
        steps=len(result.steps),
        # Step by step (the image before each primitive, and the last one): the percent
        # correct, the resolved pairs perception found, and the primitive that followed.
        percent_by_step=[s.percent for s in result.steps],
        resolved_pairs_by_step=[sum(c.resolved for c in s.result.cables) for s in result.steps],
        # of those, the pairs that join the two ends of one true cable
        resolved_pairs_right_by_step=[right for right, _ in pairs_right],
        # ended "resolved" with a pair that is not one cable (two traces swapped and met)
        ended_resolved_wrong=result.end.reason is EndReason.RESOLVED
        and bool(pairs_right)
        and pairs_right[-1][0] < pairs_right[-1][1],
        # What perception alone said of each step's answer (the tree sees these, not the
        # truth): the share of the picture's cable no trace covers, the divergence points, the
        # share of connectors in a resolved pair and of traces that ended at a connector.
        untraced_share_by_step=[round(s.result.untraced.share, 4) for s in result.steps],
        points_by_step=[len(s.result.divergence_points) for s in result.steps],
        paired_share_by_step=[_paired_share(s.result) for s in result.steps],
        connector_end_share_by_step=[_connector_end_share(s.result) for s in result.steps],
        # each trace's [start connector, end connector or None], and the objects that hide a
        # cable: with these an end rule can be worked out from the records
        trace_ends_by_step=[_trace_ends(s.result) for s in result.steps],
        hiding_objects_by_step=[
            sum(o.hides_any_cable for o in s.result.objects) for s in result.steps
        ],
        primitive_by_step=[
            s.action.primitive.value if s.action and s.action.primitive else None
            for s in result.steps
        ],
        # what the step refused to run, and why (the first _REASON_CHARS characters): no plan
        # in the image, out of the workspace, no IK, the gate, tried there before
        refusals_by_step=[
            [[r.primitive.value, r.why_not[:_REASON_CHARS]] for r in s.action.refusals]
            if s.action
            else []
            for s in result.steps
        ],
        # wall seconds of each step: the primitive before it (none for the first), its image
        # and perception; an episode ended at step k took about the first k + 1 of these and
        # the way home (so an end rule can be timed from the records)
        wall_s_by_step=[round(s.wall_s, 3) for s in result.steps],
    )
    return row


def _trace_ends(result: PerceptionResult) -> list[list[int | None]]:
    """[start, end or None] of each trace, by start connector (one trace from each)."""
    return sorted(([t.start_connector, t.end_connector] for t in result.traces), key=lambda e: e[0])


def _paired_share(result: PerceptionResult) -> float:
    n = len(result.connectors)
    return round(len(result.paired_connectors) / n, 3) if n else 0.0


def _connector_end_share(result: PerceptionResult) -> float:
    n = len(result.traces)
    ends = sum(t.stop is StopReason.CONNECTOR for t in result.traces)
    return round(ends / n, 3) if n else 0.0


def _mean(values: list[float]) -> float | None:
    return round(float(np.mean(values)), 2) if values else None


def _std(values: list[float]) -> float | None:
    return round(float(np.std(values)), 2) if values else None


def summarise(rows: list[dict[str, Any]], tiers: list[str]) -> dict[str, dict[str, Any]]:
    """The per-tier table of CONTRACTS.md §4 from the trials' rows."""
    table: dict[str, dict[str, Any]] = {}
    for key in tiers:
        mine = [r for r in rows if r["tier"] == key]
        scored = [r for r in mine if r.get("initial") is not None and r.get("final") is not None]
        initial = [r["initial"] for r in scored]
        final = [r["final"] for r in scored]
        # The highest percent any step of a trial reached (scored against the truth, so it is
        # a measure of the bench, not something the tree knows): how much a stopping rule that
        # knew when the answer was at its best could keep, against the final.
        best = [max(r["percent_by_step"]) for r in scored if r.get("percent_by_step")]
        table[key] = {
            "trials": len(mine),
            "initial_mean": _mean(initial),
            "initial_std": _std(initial),
            "final_mean": _mean(final),
            "final_std": _std(final),
            "best_step_mean": _mean(best),
            "all_correct": sum(bool(r.get("all_correct")) for r in scored),
            "primitives": {
                p.value: round(float(np.mean([r["primitives"][p.value] for r in scored])), 2)
                if scored
                else 0.0
                for p in Primitive
            },
            "crossings_mean": _mean([r["crossings"] for r in scored]),
            "tangential_mean": _mean([r["tangential"] for r in scored]),
            "perception_s_per_cable": _mean(
                [r["perception_s_per_cable"] for r in scored if r["perception_s_per_cable"]]
            ),
            "resolved_ends": sum(r.get("ended") == EndReason.RESOLVED.value for r in scored),
            "resolved_ends_wrong": sum(bool(r.get("ended_resolved_wrong")) for r in scored),
            "explained_ends": sum(r.get("ended") == EndReason.EXPLAINED.value for r in scored),
            "episode_wall_s": _mean([r["wall_s"] for r in mine]),
            "failed_trials": sum(bool(r.get("failed")) for r in mine),
        }
    return table


def run_episode_bench(
    tiers: list[str],
    per_tier: int,
    clutter: str,
    seed: int,
    workers: int,
    out_dir: Path,
    config_paths: tuple[str | None, str | None, str | None] = (None, None, None),
    method: str = "trace",
) -> dict[str, Any]:
    """Run the bench (see the module docstring) with ``method`` (``"trace"``, or
    ``"one-way"``: the baseline); returns the bench.json document."""
    specs = trial_specs(tiers, per_tier, clutter, seed, config_paths, method)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    trials_file = out_dir / "trials.json"
    # An earlier bench's summary must not stand beside this bench's trials.
    for name in ("bench.json", "bench.md", "bench.png", "trials.json"):
        (out_dir / name).unlink(missing_ok=True)

    def done(row: dict[str, Any]) -> None:
        # Each finished trial is on disk at once (written whole, then renamed): an interrupted
        # bench keeps what it measured.
        rows.append(row)
        partial = trials_file.with_suffix(".json.partial")
        partial.write_text(json.dumps(rows, indent=1))
        os.replace(partial, trials_file)
        show_progress(len(rows), len(specs), "bench")

    show_progress(0, len(specs), "bench")
    if workers <= 1:
        for spec in specs:
            done(run_trial(spec))
    else:
        context = multiprocessing.get_context("spawn")
        with context.Pool(processes=workers) as pool:
            for row in pool.imap(run_trial, specs):
                done(row)
    bench = {
        "clutter": clutter,
        "method": method,
        "seed": seed,
        "per_tier": per_tier,
        "tiers": summarise(rows, tiers),
    }
    (out_dir / "bench.json").write_text(json.dumps(bench, indent=1))
    (out_dir / "bench.md").write_text(bench_markdown(bench) + "\n")
    write_bench_chart(bench, out_dir / "bench.png")
    return bench
