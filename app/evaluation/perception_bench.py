"""The perception benchmark: percent correct and time per cable over generated scenes.

``python run.py bench-perception`` renders ``per_tier`` seeded scenes per tier with the
project's own test-scene generator (app/scenes/synthetic.py), traces each with the full
perception pipeline (image only), scores it with the CONTRACTS.md §3 metric, and prints one
table: percent correct (mean and standard deviation), scenes with every connector found (no
missing, no invented one), cables fully correct, hallucinated paths, the resolved pairs that
join the two ends of one true cable (app/evaluation/resolved_pairs.py), the traces by how
they ended (at a connector, back at their own hub, lost, in a loop, ...) with how many of each
follow their own cable to the end, how well the divergence points mark where traces go wrong
(app/evaluation/divergence_score.py; of the false points, those at a later switch of a trace
already wrong; the departures that leave any mark in the traces, where two of them meet or
part, which bounds what any comparison of the traces could catch; and the departures whose
cable's other trace went wrong too), the places where traces go wrong by their crossing angle
(app/evaluation/departure_angles.py), how many points got a motion plan, and time per cable
by stage, with the share the analysis (pairing, divergence points, plans) adds to part 1
(segmentation, connectors, tracing). ``curve_style`` picks the generator's smooth or wild
cables (tight hairpins and teardrops). Optional ``samples_dir`` adds a row for a folder
of foreign scenes (image + JSON pairs). With a noise check, every scene is traced again from
one or more copies with a little Gaussian noise added (a change a person would not see), and
the row gains the copies' mean percent correct and the mean change from the scene's own
result: what an invisible change does to the answer, and, over several copies, the answer
to expect from a scene rather than from one draw of its pixels.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from app.config import SEGMENTERS, PerceptionConfig, load_perception_config
from app.errors import TraceError
from app.evaluation.departure_angles import (
    BIN_NAMES,
    angle_bin_counts,
    caught_angles,
    departure_angles,
)
from app.evaluation.divergence_score import follow_outcomes, score_divergence
from app.evaluation.ground_truth import SceneGroundTruth, load_ground_truth
from app.evaluation.metric import score_scene, start_radius_px
from app.evaluation.resolved_pairs import resolved_pairs_right
from app.image_io import load_image
from app.perception.cable_distance import NoPlan
from app.perception.draw_pool import DrawPool
from app.perception.pipeline import PerceptionResult, perceive
from app.perception.redraws import noisy_copy
from app.perception.untraced import untraced_warning
from app.progress import show_progress
from app.scenes.synthetic import cable_mask
from app.scenes.tint import Colour, render_look

logger = logging.getLogger(__name__)

#: The seeds of a scene's noisy copies are this far apart (above any scene seed's spread).
_COPY_SEED_STRIDE = 1_000_003
STAGES = ("segmentation", "connectors", "tracing", "analysis", "total")
# Part 1 of perception (issue 2): what the analysis (pairing, divergence points, plans) adds to.
PART_ONE = ("segmentation", "connectors", "tracing")


@dataclass
class RowStats:
    """Accumulated results of one benchmark row (a tier, or a folder of samples)."""

    name: str
    percents: list[float] = field(default_factory=list)
    connectors_exact: int = 0
    cables_full: int = 0
    cables: int = 0
    hallucinated: int = 0
    # resolved pairs, and those of them that join the two ends of one true cable
    resolved_pairs: int = 0
    resolved_pairs_right: int = 0
    # for each way a trace can end (its stop reason): [traces that follow their own cable to
    # the end, all traces]
    trace_ends: dict[str, list[int]] = field(default_factory=dict)
    crossings: list[int] = field(default_factory=list)
    departures: int = 0
    caught: int = 0
    # caught, or with a point within 3 widths of the trace's first switch
    caught_at_switch: int = 0
    false_points: int = 0
    false_at_later_switch: int = 0
    # departures near a place where two traces meet or part, or near a point: what any
    # comparison of the traces could catch (app/evaluation/divergence_score.py)
    markable: int = 0
    # departures of a trace whose cable's other trace went wrong too (or was not traced)
    partner_wrong: int = 0
    # the analysis's overlap distance, widths (divergence.overlap_widths); None: the
    # departures any comparison of the traces could catch are not counted
    overlap_widths: float | None = None
    # departures by the crossing angle where they happen, in the bins of departure_angles
    departure_angle_counts: list[int] = field(default_factory=lambda: [0] * len(BIN_NAMES))
    # of those, the ones a divergence point catches
    caught_angle_counts: list[int] = field(default_factory=lambda: [0] * len(BIN_NAMES))
    points: int = 0
    plans_made: int = 0
    stage_s_per_cable: dict[str, list[float]] = field(default_factory=dict)
    segmentation_s: list[float] = field(default_factory=list)
    mask_iou: list[float] = field(default_factory=list)
    # share of the picture's cable on no trace, per scene; whether the pipeline warns of it
    # (from ``warn_share`` on)
    untraced_shares: list[float] = field(default_factory=list)
    untraced_warned: list[bool] = field(default_factory=list)
    warn_share: float = 0.05
    # with a noise check: each scene's percent correct when traced again from copies with a
    # little Gaussian noise added (see :func:`noisy_copies`), ``noise_copies`` a scene, in
    # scene order
    noisy_percents: list[float] = field(default_factory=list)
    noise_copies: int = 1

    def add(
        self, gt: SceneGroundTruth, result: PerceptionResult, truth_mask: np.ndarray | None = None
    ) -> float:
        score = score_scene(gt, [c.path for c in result.cables])
        self.segmentation_s.append(result.timing_s["segmentation"])
        if truth_mask is not None:
            self.mask_iou.append(mask_iou(result.segmentation.mask, truth_mask))
        self.percents.append(score.percent_correct)
        self.untraced_shares.append(result.untraced.share)
        self.untraced_warned.append(untraced_warning(result.untraced, self.warn_share) is not None)
        self.cables += len(gt.cables)
        self.cables_full += score.cables_fully_correct
        self.hallucinated += score.hallucinated
        right, resolved = resolved_pairs_right(gt, result)
        self.resolved_pairs_right += right
        self.resolved_pairs += resolved
        followed_flags, found = follow_outcomes(gt, result)
        for trace, followed in zip(result.traces, followed_flags, strict=True):
            counts = self.trace_ends.setdefault(trace.stop.value, [0, 0])
            counts[0] += int(followed)
            counts[1] += 1
        self.crossings.append(gt.crossings)
        self.connectors_exact += int(connectors_match(gt, result))
        div = score_divergence(gt, result, found, self.overlap_widths)
        self.departures += div.departures
        self.caught += div.caught
        self.caught_at_switch += div.caught_at_switch
        self.false_points += div.false_points
        self.false_at_later_switch += div.false_at_later_switch
        self.markable += div.markable
        self.partner_wrong += div.partner_wrong
        angles = departure_angles(gt, result, found)
        for i, n in enumerate(angle_bin_counts(angles)):
            self.departure_angle_counts[i] += n
        for i, n in enumerate(angle_bin_counts(caught_angles(angles, div))):
            self.caught_angle_counts[i] += n
        self.points += len(result.divergence_points)
        self.plans_made += sum(not isinstance(p, NoPlan) for p in result.plans)
        for stage in STAGES:
            per = result.timing_s[stage] / max(1, len(gt.cables))
            self.stage_s_per_cable.setdefault(stage, []).append(per)
        return score.percent_correct

    def add_noisy(self, gt: SceneGroundTruth, result: PerceptionResult) -> None:
        """Keep the percent correct of the scene's noisy copy, traced as ``result``."""
        self.noisy_percents.append(score_scene(gt, [c.path for c in result.cables]).percent_correct)


def noisy_copies(image: np.ndarray, sigma: float, seed: int, copies: int) -> list[np.ndarray]:
    """``copies`` noisy copies of ``image`` (``redraws.noisy_copy``); the first is seeded by
    ``seed`` itself, so that one copy is the same whatever ``copies`` is."""
    return [noisy_copy(image, sigma, seed + _COPY_SEED_STRIDE * j) for j in range(copies)]


def _noise_columns(r: RowStats) -> str:
    if not r.noisy_percents:
        return "- | - |"
    noisy = np.array(r.noisy_percents).reshape(len(r.percents), r.noise_copies)
    change = np.abs(noisy - np.array(r.percents)[:, None])
    return f"{noisy.mean():.1f} | {change.mean():.1f} |"


def mask_iou(mask: np.ndarray, truth_mask: np.ndarray) -> float:
    """Intersection over union of a segmentation mask (brought to the image's size) and the
    true cable mask."""
    h, w = truth_mask.shape
    mask = cv2.resize(mask, (w, h), interpolation=cv2.INTER_NEAREST) > 0
    truth = truth_mask > 0
    union = np.logical_or(mask, truth).sum()
    return float(np.logical_and(mask, truth).sum() / union) if union else 1.0


def connectors_match(gt: SceneGroundTruth, result: PerceptionResult) -> bool:
    """Every true connector found (within the metric's start radius) and none invented."""
    true = np.array([end for c in gt.cables for end in (c.path[0], c.path[-1])], np.float64)
    found = np.array([c.xy for c in result.connectors], np.float64).reshape(-1, 2)
    if len(found) != len(true):
        return False
    if len(true) == 0:
        return True
    r = start_radius_px(gt.cable_width_px, gt.px_per_cm)
    d = np.linalg.norm(true[:, None, :] - found[None, :, :], axis=2)
    return bool((d.min(axis=1) <= r).all() and (d.min(axis=0) <= r).all())


def _synthetic_scene(
    tier: int,
    seed: int,
    width: int,
    height: int,
    style: str,
    backdrop: str,
    polarity: str,
    rim_strength: float = 1.0,
    shading: float = 1.0,
    colours: tuple[Colour, Colour] | None = None,
):
    from app.scenes.synthetic import tier_spec

    spec = tier_spec(
        tier,
        width,
        height,
        curve_style=style,
        backdrop=backdrop,
        polarity=polarity,
        rim_strength=rim_strength,
        shading=shading,
    )
    return render_look(spec, seed, colours)


def _by_angle(caught: list[int], departures: list[int]) -> str:
    """``caught/departures`` per angle bin, the bins separated by commas."""
    return ", ".join(f"{c}/{n}" for c, n in zip(caught, departures, strict=True))


def _by_end(trace_ends: dict[str, list[int]]) -> str:
    """``reason right/all`` for every way the traces ended, the commonest first."""
    ordered = sorted(trace_ends.items(), key=lambda kv: (-kv[1][1], kv[0]))
    return ", ".join(f"{k.replace('_', ' ')} {r}/{n}" for k, (r, n) in ordered) or "-"


def _by_warning(r: RowStats) -> str:
    """Mean percent correct of the scenes the untraced-cable warning flags and of the others,
    with their counts."""
    pct, warned = np.array(r.percents), np.array(r.untraced_warned, bool)

    def mean(m: np.ndarray) -> str:
        return f"{pct[m].mean():.1f} ({int(m.sum())})" if m.any() else f"- ({int(m.sum())})"

    return f"{mean(warned)} / {mean(~warned)}"


def _format_table(rows: list[RowStats]) -> str:
    head = (
        "| scenes | n | percent correct | connectors exact | cables fully correct | "
        "hallucinated | resolved pairs right | traces that follow their cable, by how they "
        "ended | crossings | departures caught | "
        "caught at the departure or its switch | false points/scene | "
        "false at a later switch | departures near two traces meeting or parting | "
        "departures whose cable's other trace went wrong too | "
        "departures caught, by crossing angle ("
        + ", ".join(BIN_NAMES)
        + ") | untraced share | percent correct, warned untraced / not (scenes) | plans made | "
        "seg s/cable | conn s/cable | trace s/cable | analysis s/cable | total s/cable | "
        "analysis / part 1 | seg s/image | mask IoU | percent correct, noisy copies | "
        "mean change per scene, noisy copies |"
    )
    lines = [head, "|" + "---|" * 29]
    for r in rows:
        p = np.array(r.percents) if r.percents else np.zeros(1)
        t = {k: float(np.mean(v)) for k, v in r.stage_s_per_cable.items()}
        part_one = sum(t.get(k, 0.0) for k in PART_ONE)
        lines.append(
            f"| {r.name} | {len(r.percents)} | {p.mean():.1f} ± {p.std():.1f} | "
            f"{r.connectors_exact}/{len(r.percents)} | {r.cables_full}/{r.cables} | "
            f"{r.hallucinated} | {r.resolved_pairs_right}/{r.resolved_pairs} | "
            f"{_by_end(r.trace_ends)} | "
            f"{np.mean(r.crossings) if r.crossings else 0:.1f} | "
            f"{r.caught}/{r.departures} | {r.caught_at_switch}/{r.departures} | "
            f"{r.false_points / max(1, len(r.percents)):.2f} | "
            f"{r.false_at_later_switch}/{r.false_points} | "
            f"{r.markable}/{r.departures} | {r.partner_wrong}/{r.departures} | "
            f"{_by_angle(r.caught_angle_counts, r.departure_angle_counts)} | "
            f"{np.mean(r.untraced_shares) if r.untraced_shares else 0:.3f} | {_by_warning(r)} | "
            f"{r.plans_made}/{r.points} | "
            f"{t.get('segmentation', 0):.3f} | {t.get('connectors', 0):.3f} | "
            f"{t.get('tracing', 0):.3f} | {t.get('analysis', 0):.3f} | {t.get('total', 0):.3f} | "
            f"{100 * t.get('analysis', 0) / max(part_one, 1e-9):.0f}% | "
            f"{np.mean(r.segmentation_s) if r.segmentation_s else 0:.3f} | "
            f"{f'{np.mean(r.mask_iou):.3f}' if r.mask_iou else '-'} | {_noise_columns(r)}"
        )
    return "\n".join(lines)


def run_perception_bench(
    tiers: list[int],
    per_tier: int,
    seed: int,
    width: int = 1920,
    height: int = 1080,
    curve_style: str = "smooth",
    rim_strength: float = 1.0,
    shading: float = 1.0,
    config_path: str | None = None,
    samples_dir: str | None = None,
    out_dir: Path | None = None,
    cfg: PerceptionConfig | None = None,
    renderer: str = "synthetic",
    clutter: str = "none",
    backdrop: str = "plain",
    segmenters: list[str] | None = None,
    threads: int | None = None,
    polarity: str = "light_on_dark",
    given_starts: bool = False,
    grey: bool = False,
    noise_check_sigma: float | None = None,
    noise_copies: int = 1,
    colours: tuple[Colour, Colour] | None = None,
) -> str:
    """Run the benchmark; return the printed table (and write JSON to ``out_dir``).

    ``renderer``: ``"synthetic"`` (the OpenCV drawings, fast) or ``"sim"`` (scenes settled and
    rendered in the simulated cell at its camera's size, with ``clutter``; ``width``,
    ``height``, ``curve_style``, ``rim_strength``, ``shading``, ``backdrop`` and ``polarity``
    are the synthetic renderer's).
    ``segmenters``: each scene is traced once with each of these segmenters, one row per tier
    and segmenter (default: the config's own). ``threads``: OpenCV's and onnxruntime's thread
    count (1 measures the time on one core; default: as configured); with redraws, each
    picture's draws are traced side by side in ``redraws.workers`` processes unless
    ``threads`` is set. ``given_starts``: trace
    from both true ends of every cable (like ``trace --starts``) instead of the connectors
    found in the image. ``grey``: the image is turned grey (three equal channels) first.
    ``noise_check_sigma``: every scene is traced again from ``noise_copies`` copies
    (:func:`noisy_copies`) with this many grey levels of noise (seeded by the scene), and each
    row gains the copies' mean percent correct and their mean change from the scene's own
    result (how much an invisible change moves the answer)."""
    if noise_check_sigma is not None and not noise_check_sigma > 0:
        raise TraceError(f"the noise check's sigma must be above 0, got {noise_check_sigma}")
    if per_tier < 0 or (per_tier == 0 and not samples_dir):
        raise TraceError(f"nothing to benchmark: {per_tier} scenes a tier and no samples folder")
    if noise_copies < 1:
        raise TraceError(f"the noise check needs at least one copy, got {noise_copies}")
    if noise_copies > 1 and noise_check_sigma is None:
        raise TraceError("noisy copies need a noise check (its sigma)")
    if renderer not in ("synthetic", "sim"):
        raise TraceError(f"renderer must be synthetic or sim, got {renderer!r}")
    if renderer == "synthetic" and clutter != "none":
        raise TraceError("clutter needs the simulated cell (renderer sim)")
    if renderer == "sim" and (
        backdrop != "plain" or polarity != "light_on_dark" or rim_strength != 1 or shading != 1
    ):
        raise TraceError(
            "backdrop, polarity, rim strength and shading are options of the synthetic renderer"
        )
    if colours is not None and (renderer != "synthetic" or polarity != "light_on_dark"):
        raise TraceError("colours are for the synthetic renderer, and set the polarity themselves")
    if renderer == "sim":
        from app.sim.sim_scene import render_sim_scene  # pybullet only when it is asked for

    if samples_dir and not Path(samples_dir).is_dir():
        raise TraceError(f"{samples_dir}: no such folder")
    base = cfg or load_perception_config(config_path)
    names = segmenters or [base.segmentation.segmenter]
    for name in names:
        if name not in SEGMENTERS:
            raise TraceError(f"segmenter must be one of {', '.join(SEGMENTERS)}, got {name!r}")
    if threads is not None:
        if threads < 1:
            raise TraceError(f"threads must be >= 1, got {threads}")
        cv2.setNumThreads(threads)
        base = base.with_segmentation(learned_threads=threads)
    cfgs = {n: base.with_segmentation(segmenter=n) for n in names}
    rows: list[RowStats] = []
    if per_tier == 0:
        tiers = []  # the samples folder alone

    def row_stats(name: str) -> RowStats:
        """An empty row of the table, named ``name``."""
        return RowStats(
            name=name,
            warn_share=base.untraced.warn_share,
            overlap_widths=base.divergence.overlap_widths,
            noise_copies=noise_copies,
        )

    def copies_of(image: np.ndarray, seed: int) -> list[np.ndarray]:
        """The noise check's copies of one scene (none without a noise check)."""
        if noise_check_sigma is None:
            return []
        return noisy_copies(image, noise_check_sigma, seed, noise_copies)

    # each picture's redraws side by side, as in an episode (app/perception/draw_pool.py);
    # one process where the threads are set, so that the times are those threads'
    with DrawPool.for_redraws(base.redraws, side_by_side=threads is None) as draws:
        total = len(tiers) * per_tier
        done = 0
        started = time.perf_counter()
        for tier in tiers:
            if renderer == "sim":
                label = f"tier {tier} (simulated cell, clutter {clutter}"
            else:
                cables = "dark cables" if polarity == "dark_on_light" else "light cables"
                if colours is not None:
                    cables = "cables {} on {}".format(
                        *(",".join(str(v) for v in c) for c in colours)
                    )
                label = f"tier {tier} ({width}x{height}, {curve_style} {cables}, {backdrop} table"
                if rim_strength != 1 or shading != 1:
                    label += f", rim {rim_strength:g}, shading {shading:g}"
            label += ", grey" if grey else ""
            label += ", true starts" if given_starts else ""
            tier_rows = {n: row_stats(f"{label}, {n})") for n in names}
            for k in range(per_tier):
                scene_seed = seed * 100_003 + tier * 1_000 + k
                if renderer == "sim":
                    image, truth = render_sim_scene(tier, scene_seed, clutter)
                else:
                    image, truth = _synthetic_scene(
                        tier,
                        scene_seed,
                        width,
                        height,
                        curve_style,
                        backdrop,
                        polarity,
                        rim_strength,
                        shading,
                        colours,
                    )
                gt = SceneGroundTruth.from_dict(truth, source=f"tier{tier}/{scene_seed}")
                truth_mask = cable_mask(truth) if clutter != "foreground" else None
                if grey:
                    image = cv2.cvtColor(
                        cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), cv2.COLOR_GRAY2RGB
                    )
                starts = (
                    [tuple(end) for c in gt.cables for end in (c.path[0], c.path[-1])]
                    if given_starts
                    else None
                )
                noisy = copies_of(image, scene_seed)
                for n in names:
                    result = perceive(image, cfgs[n], starts=starts, draws=draws)
                    pct = tier_rows[n].add(gt, result, truth_mask)
                    logger.info("tier %d seed %d, %s: %.1f%%", tier, scene_seed, n, pct)
                    for copy in noisy:
                        tier_rows[n].add_noisy(
                            gt, perceive(copy, cfgs[n], starts=starts, draws=draws)
                        )
                done += 1
                show_progress(done, total, "bench")
            rows.extend(tier_rows.values())
        if samples_dir:
            sample_rows = {n: row_stats(f"samples: {Path(samples_dir).name}, {n}") for n in names}
            for k, gt_path in enumerate(sorted(Path(samples_dir).glob("*.json"))):
                image = next(
                    (p for p in gt_path.parent.glob(gt_path.stem + ".*") if p.suffix != ".json"),
                    None,
                )
                if image is None:
                    continue
                rgb, gt = load_image(image), load_ground_truth(gt_path)
                noisy = copies_of(rgb, k)
                for n in names:
                    sample_rows[n].add(gt, perceive(rgb, cfgs[n], draws=draws))
                    for copy in noisy:
                        sample_rows[n].add_noisy(gt, perceive(copy, cfgs[n], draws=draws))
            rows.extend(sample_rows.values())
    table = _format_table(rows)
    elapsed = time.perf_counter() - started
    cores = f", {threads} thread(s)" if threads is not None else ""
    processes = (
        f"each picture's draws in {draws.workers} processes" if draws.workers > 1 else "one process"
    )
    table += f"\n(seed {seed}, {elapsed:.0f} s wall, {processes}{cores})"
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "bench_perception.json").write_text(
            json.dumps({"seed": seed, "rows": [asdict(r) for r in rows]}, indent=1) + "\n"
        )
    return table
