"""The passive perception pipeline: image -> segmentation -> hubs -> connectors -> traces.

This is the only entry point the CLI and (later) the behaviour tree call for perception. It uses
the image alone.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.config import PerceptionConfig
from app.perception.connectors import (
    arrival_labels,
    connectors_from_points,
    connectors_on_hubs,
    free_cable_ends,
    hub_label_image,
)
from app.perception.divergence import DivergencePoint, find_divergence_points
from app.perception.hubs import detect_hubs
from app.perception.pairing import CableResult, pair_traces
from app.perception.segmentation import CableMask, segment_cables
from app.perception.tracer import CableTracer
from app.perception.types import Connector, Hub, Polarity, Trace

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class PerceptionResult:
    """Everything perception found in one image (image pixels throughout)."""

    width: int
    height: int
    cable_width_px: float
    polarity: Polarity
    hubs: tuple[Hub, ...]
    connectors: tuple[Connector, ...]
    traces: tuple[Trace, ...]  # one per connector, in connector order
    cables: tuple[CableResult, ...]
    divergence_points: tuple[DivergencePoint, ...]
    timing_s: dict[str, float]
    warnings: tuple[str, ...]
    segmentation: CableMask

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
) -> PerceptionResult:
    """Trace every cable in an RGB uint8 image; from ``starts`` when given, else from the
    connectors found in the image (hubs first, free cable ends when there is no hub)."""
    t0 = time.perf_counter()
    timing: dict[str, float] = {}
    warnings: list[str] = []

    seg = segment_cables(rgb, cfg.segmentation)
    t1 = time.perf_counter()
    timing["segmentation"] = t1 - t0

    hubs: list[Hub] = []
    if starts:
        connectors = connectors_from_points(starts)
    else:
        hubs = detect_hubs(seg, cfg.hubs)
        connectors = connectors_on_hubs(seg, hubs, cfg.hubs)
        if not connectors and not seg.is_empty:
            msg = (
                "no hub found in the image: tracing from the free cable ends instead"
                if not hubs
                else "no cable enters any hub: tracing from the free cable ends instead"
            )
            warnings.append(msg)
            logger.warning(msg)
            connectors = free_cable_ends(seg, cfg.hubs)
    t2 = time.perf_counter()
    timing["connectors"] = t2 - t1

    traces: list[Trace] = []
    if connectors and not seg.is_empty:
        tracer = CableTracer(
            seg,
            connectors,
            hub_label_image(seg, hubs),
            arrival_labels(seg, connectors, cfg.tracer.arrive_radius_widths),
            cfg.tracer,
        )
        traces = [tracer.trace(c) for c in connectors]
    elif connectors:
        warnings.append("no cable found in the image")
    cables = pair_traces(traces, cfg.divergence.overlap_widths * seg.cable_width_px)
    t3 = time.perf_counter()
    timing["tracing"] = t3 - t2
    divergence = find_divergence_points(traces, cables, seg.cable_width_px, cfg.divergence)
    t4 = time.perf_counter()
    timing["divergence"] = t4 - t3
    timing["total"] = t4 - t0
    if len(connectors) % 2 == 1 and not starts:
        warnings.append(f"odd number of connectors ({len(connectors)}): one cannot be paired")
    h, w = rgb.shape[:2]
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
        timing_s=timing,
        warnings=tuple(warnings),
        segmentation=seg,
    )
    timing["per_cable"] = timing["total"] / max(1, result.estimated_cables)
    return result
