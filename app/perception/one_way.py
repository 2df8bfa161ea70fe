"""The one-way baseline of the ablation (HANDLOOM 2.0-like): one trace per cable and heuristic
triggers, in place of TRACE's bi-directional analysis.

- **One-directional tracing:** each cable is traced once, from the connectors on one side of
  the workspace: those of the hubs left of the hubs' middle (without hubs, the left half of the
  free cable ends).
- **Acceptance:** a trace that ends at a connector is taken as that cable, with no check from
  the other end (nothing can contradict it).
- **Heuristic triggers:** where a trace got lost (it stopped away from any connector), that is
  where the picture is ambiguous: a trigger point at its last point, compared with the other
  trace that passes nearest to it (a trace alone gets none: there is nothing to part it from).
  Triggers are classified by density like divergence points (each cable counted once) and get
  the same plans.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.config import DivergenceConfig
from app.perception.divergence import DivergencePoint, classify_points
from app.perception.pairing import CableResult
from app.perception.types import Connector, Hub, StopReason, Trace


def one_way_starts(connectors: Sequence[Connector], hubs: Sequence[Hub]) -> list[Connector]:
    """The connectors one-way tracing starts from (see the module docstring)."""
    if not connectors:
        return []
    if hubs:
        centres = {h.id: 0.5 * (h.box[0] + h.box[2]) for h in hubs}
        middle = float(np.mean(list(centres.values())))
        left = [c for c in connectors if c.hub is not None and centres.get(c.hub, middle) < middle]
        if left:
            return left
    xs = np.array([c.xy[0] for c in connectors])
    return [c for c in connectors if c.xy[0] <= np.median(xs)]


def one_way_cables(traces: Sequence[Trace]) -> list[CableResult]:
    """Every trace as a cable, resolved when it ended at a connector."""
    return [
        CableResult(
            id=k,
            connectors=(t.start_connector, t.end_connector),
            resolved=t.stop is StopReason.CONNECTOR,
            path=t.path,
            stop=t.stop,
            traces=(k,),
        )
        for k, t in enumerate(traces)
    ]


def stop_triggers(
    traces: Sequence[Trace], width_px: float, cfg: DivergenceConfig
) -> list[DivergencePoint]:
    """A trigger where each lost trace stopped, against the nearest other trace."""
    found: list[tuple[np.ndarray, int, int]] = []
    radius = cfg.density_radius_widths * width_px
    for i, t in enumerate(traces):
        if t.stop is StopReason.CONNECTOR or len(t.path) < 2:
            continue
        end = np.asarray(t.path[-1], dtype=np.float64)
        best: tuple[float, int] | None = None
        for j, other in enumerate(traces):
            if j == i or len(other.path) < 2:
                continue
            gap = float(np.min(np.linalg.norm(other.path - end, axis=1)))
            if gap <= radius and (best is None or gap < best[0]):
                best = (gap, j)
        if best is not None:
            found.append((end, i, best[1]))
    return classify_points(found, traces, width_px, cfg, traces_per_cable=1)
