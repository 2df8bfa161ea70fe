"""The perception pipeline: image -> segmentation -> hubs -> connectors -> traces -> pairs ->
divergence points -> the motion plan (in pixels) for each point -> the cable no trace covers;
and the foreground objects lying on the cables, with the traces each one hides.

This is the only entry point the CLI and (later) the behaviour tree call for perception. It uses
the image alone. With ``redraws.copies`` set, it traces noisy copies of the image too and keeps
the draw that leaves the least cable untraced, and of draws tied on that, the one the junction
guide, asked along the traces run backwards, disagrees with least (app/perception/redraws.py,
backward_check.py); with
``second_tries.passes`` set, it traces again along the other branch at each divergence point and
keeps what makes the answer explain more of the picture (app/perception/second_tries.py).
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from app.config import PerceptionConfig
from app.perception.backward_check import BackwardChecker
from app.perception.cable_distance import (
    CableDistance,
    NoPlan,
    cable_distance,
    with_hub_distance,
)
from app.perception.connectors import (
    arrival_labels,
    connectors_from_points,
    connectors_on_hubs,
    free_cable_ends,
    hub_label_image,
    with_unclaimed_cable_ends,
)
from app.perception.divergence import DivergencePoint, find_divergence_points
from app.perception.draw_pool import IN_PROCESS, DrawPool
from app.perception.hubs import detect_hubs
from app.perception.junction_model import load_junction_model
from app.perception.motion_plans import MotionPlan, plan_for
from app.perception.objects import SceneObject, detect_objects, mark_occlusions
from app.perception.one_way import one_way_cables, one_way_starts, stop_triggers
from app.perception.pairing import CableResult, pair_traces
from app.perception.redraws import copy_seed, kept_draw, noisy_copy
from app.perception.second_tries import Consistency, SecondTry, agreeing_pairs, second_tries
from app.perception.segmentation import CableMask
from app.perception.segmenters import segment
from app.perception.tracer import CableTracer
from app.perception.types import Connector, Hub, Polarity, Trace
from app.perception.untraced import (
    NOTHING_UNTRACED,
    UntracedCable,
    find_untraced_cable,
    untraced_warning,
)

logger = logging.getLogger(__name__)

#: Perception methods: TRACE's, and the one-way baseline of the ablation.
METHODS = ("trace", "one-way")


@dataclass(frozen=True)
class PerceptionResult:
    """Everything perception found in one image (image pixels throughout)."""

    width: int
    height: int
    cable_width_px: float
    polarity: Polarity
    hubs: tuple[Hub, ...]
    connectors: tuple[Connector, ...]
    traces: tuple[Trace, ...]  # one per start connector, in connector order
    cables: tuple[CableResult, ...]
    divergence_points: tuple[DivergencePoint, ...]
    plans: tuple[MotionPlan, ...]  # one per divergence point, in the same order
    timing_s: dict[str, float]
    warnings: tuple[str, ...]
    segmentation: CableMask
    # The Cable Distance Transform, when there was a divergence point to plan for.
    cdt: CableDistance | None = None
    # Foreground objects lying on the cables, each with the traces it hides part of.
    objects: tuple[SceneObject, ...] = ()
    # The cable in the picture that no trace covers.
    untraced: UntracedCable = NOTHING_UNTRACED
    # With redraws (app/perception/redraws.py): every draw's untraced share, the image's own
    # first, and which draw this result is (0: the image itself). Empty without redraws.
    draw_untraced_shares: tuple[float, ...] = ()
    # ... and every draw's backward disagreements (app/perception/backward_check.py), empty
    # when ties were not broken by them
    draw_disagreements: tuple[int, ...] = ()
    draw: int = 0
    # The kept second tries along the other branch at divergence points
    # (app/perception/second_tries.py), in the order they were kept.
    second_tries: tuple[SecondTry, ...] = ()

    @property
    def paired_connectors(self) -> set[int]:
        """Connectors that belong to a resolved pair."""
        return {c for cab in self.cables if cab.resolved for c in cab.connectors if c is not None}

    @property
    def estimated_cables(self) -> int:
        """How many cables the picture holds, as far as perception can tell."""
        return max((len(self.connectors) + 1) // 2, 1 if self.cables else 0)


def perceive(
    rgb: np.ndarray,
    cfg: PerceptionConfig,
    starts: Sequence[tuple[float, float]] | None = None,
    method: str = "trace",
    draws: DrawPool = IN_PROCESS,
) -> PerceptionResult:
    """Trace every cable in an RGB uint8 image; from ``starts`` when given, else from the
    connectors found in the image (hubs first, free cable ends when there is no hub).

    ``method`` is ``"trace"`` (TRACE: a trace from every connector, the bi-directional
    analysis) or ``"one-way"`` (the ablation's baseline, :mod:`app.perception.one_way`: one
    trace per cable and triggers where traces got lost). With redraws, ``draws`` traces them
    (:mod:`app.perception.draw_pool`: side by side in its worker processes; the same answer
    as one after another here)."""
    if method not in METHODS:
        raise ValueError(f"perception method must be one of {METHODS}, got {method!r}")
    if cfg.redraws.copies == 0:
        return _perceive_once(rgb, cfg, starts, method)
    t0 = time.perf_counter()
    jobs = [(rgb, cfg, starts, method, copy) for copy in range(cfg.redraws.copies + 1)]
    results = draws.map(_draw, jobs)
    shares = tuple(d.untraced.share for d in results)
    counts: tuple[int, ...] = ()
    if cfg.redraws.backward_check and cfg.tracer.junction_guide_weight > 0:
        # read over the image itself, whichever copy a draw was traced on; the draws in one
        # group per worker, so that each builds one checker
        mask, n = results[0].segmentation, len(results)
        bounds = [n * g // draws.workers for g in range(draws.workers + 1)]
        groups = [
            (mask, cfg, tuple(d.traces for d in results[a:b]))
            for a, b in itertools.pairwise(bounds)
            if b > a
        ]
        counts = tuple(c for group in draws.map(_disagreements, groups) for c in group)
    k = kept_draw(shares, counts or None, cfg.redraws.tie_share)
    kept = results[k]
    timing = dict(kept.timing_s)
    # total and per cable are all the draws' (what the answer cost); the stages' times stay the
    # kept draw's own
    timing["total"] = time.perf_counter() - t0
    timing["per_cable"] = timing["total"] / max(1, kept.estimated_cables)
    logger.info(
        "redraws: kept draw %d of %d (untraced shares %s, backward disagreements %s)",
        k,
        len(results),
        shares,
        counts,
    )
    return replace(
        kept, timing_s=timing, draw_untraced_shares=shares, draw_disagreements=counts, draw=k
    )


def _draw(
    job: tuple[np.ndarray, PerceptionConfig, Sequence[tuple[float, float]] | None, str, int],
) -> PerceptionResult:
    """One draw: the picture itself (copy 0) or its noisy copy number ``copy``, traced."""
    rgb, cfg, starts, method, copy = job
    if copy > 0:
        rgb = noisy_copy(rgb, cfg.redraws.noise_grey_levels, copy_seed(cfg.redraws.seed, copy))
    return _perceive_once(rgb, cfg, starts, method)


def _disagreements(
    job: tuple[CableMask, PerceptionConfig, tuple[tuple[Trace, ...], ...]],
) -> list[int]:
    """The backward check's disagreements of some draws' traces, over the picture's own mask
    (one checker for them all)."""
    mask, cfg, draw_traces = job
    checker = BackwardChecker(
        mask,
        load_junction_model(cfg.tracer),
        cfg.redraws.disagreement_deg,
        cfg.redraws.disagreement_ratio,
    )
    return [checker.check(traces).disagreements for traces in draw_traces]


def _perceive_once(
    rgb: np.ndarray,
    cfg: PerceptionConfig,
    starts: Sequence[tuple[float, float]] | None,
    method: str,
) -> PerceptionResult:
    """:func:`perceive` on the image as it is."""
    one_way = method == "one-way"
    t0 = time.perf_counter()
    timing: dict[str, float] = {}
    warnings: list[str] = []

    seg = segment(rgb, cfg.segmentation)
    t1 = time.perf_counter()
    timing["segmentation"] = t1 - t0

    # Foreground objects, from the image whether or not cables or starts were found (the hubs,
    # looked for even with given starts, must not become objects). They come before the
    # connectors: a cable stopping at an object's edge runs under it, it does not end there.
    hubs = detect_hubs(seg, cfg.hubs)
    t_hubs = time.perf_counter()
    objects = detect_objects(rgb, seg, hubs, cfg.objects)
    t_objects = time.perf_counter()
    if starts:
        hubs = []
        connectors = connectors_from_points(starts)
    else:
        connectors = connectors_on_hubs(seg, hubs, cfg.hubs)
        if connectors:
            connectors = with_unclaimed_cable_ends(seg, hubs, objects, connectors, cfg.hubs)
        elif not seg.is_empty:
            msg = (
                "no hub found in the image: tracing from the free cable ends instead"
                if not hubs
                else "no cable enters any hub: tracing from the free cable ends instead"
            )
            warnings.append(msg)
            logger.warning(msg)
            connectors = free_cable_ends(seg, cfg.hubs)
    t2 = time.perf_counter()
    timing["connectors"] = (t2 - t1) - (t_objects - t_hubs)

    traces: list[Trace] = []
    tracer = None
    if connectors and not seg.is_empty:
        tracer = CableTracer(
            seg,
            connectors,
            hub_label_image(seg, hubs),
            arrival_labels(seg, connectors, cfg.tracer.arrive_radius_widths),
            cfg.tracer,
            load_junction_model(cfg.tracer) if cfg.tracer.junction_guide_weight > 0 else None,
        )
        starting = one_way_starts(connectors, hubs) if one_way else connectors
        traces = [tracer.trace(c) for c in starting]
    elif connectors:
        warnings.append("no cable found in the image")
    t3 = time.perf_counter()
    timing["tracing"] = t3 - t2

    # Analysis (METHOD.md steps 5-8): pairs, divergence points, and a plan for each point.
    agree_px = cfg.divergence.overlap_widths * seg.cable_width_px

    def paired(answer: Sequence[Trace]) -> list[CableResult]:
        return pair_traces(answer, agree_px, cfg.divergence.pair_agreement)

    cables = one_way_cables(traces) if one_way else paired(traces)
    t4 = time.perf_counter()
    # The cable no trace covers: a measure of the answer, and where divergence points move to.
    untraced = find_untraced_cable(seg, traces, hubs, connectors, cfg.untraced)
    t_untraced = time.perf_counter()
    if one_way:
        divergence = stop_triggers(traces, seg.cable_width_px, cfg.divergence)
    else:
        divergence = find_divergence_points(
            traces, cables, seg.cable_width_px, cfg.divergence, untraced.stretches
        )
    t5 = time.perf_counter()
    tries: list[SecondTry] = []
    if not one_way and divergence and tracer is not None and cfg.second_tries.passes > 0:

        def consistency_of(answer: Sequence[Trace]) -> Consistency:
            pairs = paired(answer)
            agreeing = agreeing_pairs(pairs, answer, agree_px, cfg.second_tries.pair_agreement)
            share = find_untraced_cable(seg, answer, hubs, connectors, cfg.untraced).share
            return Consistency(agreeing, share)

        def points_of(answer: Sequence[Trace]):
            again = paired(answer)
            bare = find_untraced_cable(seg, answer, hubs, connectors, cfg.untraced).stretches
            found = find_divergence_points(answer, again, seg.cable_width_px, cfg.divergence, bare)
            return [(d.xy, d.traces) for d in found]

        first = [(d.xy, d.traces) for d in divergence]
        traces, tries = second_tries(
            tracer, seg, connectors, traces, first, points_of, consistency_of, cfg.second_tries
        )
        if tries:
            cables = paired(traces)
            untraced = find_untraced_cable(seg, traces, hubs, connectors, cfg.untraced)
            divergence = find_divergence_points(
                traces, cables, seg.cable_width_px, cfg.divergence, untraced.stretches
            )
    t_tries = time.perf_counter()
    h, w = rgb.shape[:2]
    cdt = None
    if divergence:
        cdt = with_hub_distance(cable_distance(seg, (w, h)), hubs, connectors)
    plans = tuple(plan_for(d, traces, cdt, seg.cable_width_px, cfg.plans) for d in divergence)
    for d, plan in zip(divergence, plans, strict=True):
        if isinstance(plan, NoPlan):
            msg = f"no plan for the {d.kind.value} point at ({d.xy[0]:.0f}, {d.xy[1]:.0f}): "
            warnings.append(msg + plan.reason)
            logger.info(warnings[-1])
    t6 = time.perf_counter()
    msg = untraced_warning(untraced, cfg.untraced.warn_share)
    if msg is not None:
        warnings.append(msg)
        logger.info(msg)  # frequent: it is in the result's warnings, which trace prints
    t7 = time.perf_counter()

    objects = mark_occlusions(objects, traces, seg, cfg.objects)
    t8 = time.perf_counter()
    timing["pairing"] = t4 - t3
    timing["divergence"] = t5 - t_untraced
    timing["second_tries"] = t_tries - t5
    timing["plans"] = t6 - t_tries
    timing["untraced"] = t_untraced - t4
    timing["analysis"] = t7 - t3
    timing["objects"] = (t_objects - t_hubs) + (t8 - t7)
    timing["total"] = t8 - t0
    if len(connectors) % 2 == 1 and not starts:
        warnings.append(f"odd number of connectors ({len(connectors)}): one cannot be paired")
    result = PerceptionResult(
        width=w,
        height=h,
        cable_width_px=seg.cable_width_px,
        polarity=seg.polarity,
        hubs=tuple(hubs),
        connectors=tuple(connectors),
        traces=tuple(traces),
        cables=tuple(cables),
        divergence_points=tuple(divergence),
        plans=plans,
        timing_s=timing,
        warnings=tuple(warnings),
        segmentation=seg,
        cdt=cdt,
        objects=objects,
        untraced=untraced,
        second_tries=tuple(tries),
    )
    timing["per_cable"] = timing["total"] / max(1, result.estimated_cables)
    return result
