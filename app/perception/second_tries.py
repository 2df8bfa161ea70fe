"""Second tries: where two traces went apart, the other branch, traced, and kept when the answer
is more consistent with it.

A divergence point (:mod:`app.perception.divergence`) is where one of its two traces took the
wrong branch of a junction, and the picture alone often cannot say which. Each cable is traced
from both ends, though, and a right answer is consistent: its traces pair up and agree, and
together they cover all the cable in the picture (:mod:`app.perception.untraced`). So for each
point, each of its two traces that did not end at a connector (it got lost, ran into a hub or
back to its own hub, looped, or left the picture; with ``connector_ends_too`` every trace) is
traced again from its own point nearest there, along each
other branch that leaves that point (a direction with cable for ``probe_widths`` ahead,
``min_turn_deg`` or more from the branch the trace took, within ``max_turn_deg`` of the
direction it came in): the trace is run again and turned onto that branch there
(:meth:`CableTracer.trace_on`), carrying on from there as always.

A second try is kept when the answer explains more of the picture with it and is no less
consistent: at least ``untraced_gain`` of the picture's cable less untraced, and no fewer
agreeing pairs (resolved pairs whose two traces each lie within the overlap distance of the
other for at least ``pair_agreement`` of their points). More pairs alone are not enough: where
two cables swap at a crossing, a try can end at the connector whose trace ends at its start
while both run over the wrong cable in between. Nor is a try kept that ends worse than the
trace did: back at its own hub (cables run from hub to hub) where the trace had reached
another hub's connector or merely got lost, or lost where the trace had reached a connector.

The first kept try of a trace ends that trace's tries at the point; each pass looks again at
the divergence points of the answer so far, until one keeps nothing (at most ``passes``; 0:
no second tries, the shipped default: measured in docs/MEASUREMENTS.md, "Second tries", it
takes about as long as the tracing and is not yet a gain on every kind of scene). It reads only the
image's cable mask and the traces, like everything else in perception.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from app.config import SecondTryConfig
from app.perception.pairing import CableResult, path_agreement
from app.perception.segmentation import CableMask
from app.perception.tracer import CableTracer
from app.perception.types import Connector, StopReason, Trace

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Consistency:
    """How consistent an answer is: its resolved pairs whose traces agree, and the share of
    the picture's cable that no trace covers."""

    agreeing: int  # resolved pairs whose two traces agree (agreeing_pairs)
    untraced_share: float


@dataclass(frozen=True)
class SecondTry:
    """A kept second try: trace ``trace`` (its index), traced again from ``xy`` (image
    pixels) along ``heading_rad``, and the answer's consistency before and after."""

    trace: int
    xy: tuple[float, float]
    heading_rad: float
    before: Consistency
    after: Consistency


def agreeing_pairs(
    cables: Sequence[CableResult], traces: Sequence[Trace], tol_px: float, share: float
) -> int:
    """How many resolved pairs of ``cables`` have two traces that agree: each lies within
    ``tol_px`` of the other for at least ``share`` of its points."""
    n = 0
    for cable in cables:
        if not cable.resolved or len(cable.traces) != 2:
            continue
        a, b = (np.asarray(traces[i].path, np.float64) for i in cable.traces)
        if len(a) < 2 or len(b) < 2:
            continue
        n += int(path_agreement(a, b, tol_px) >= share)
    return n


def _heading(path: np.ndarray, a: int, b: int) -> float:
    v = path[b] - path[a]
    return math.atan2(float(v[1]), float(v[0]))


def _turn(a: float, b: float) -> float:
    """|a - b| in radians, wrapped to [0, pi]."""
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)


def other_branches(seg: CableMask, path: np.ndarray, k: int, cfg: SecondTryConfig) -> list[float]:
    """The directions (radians, image axes) in which cable leaves ``path[k]`` other than the
    one the trace took, best covered first (at most ``cfg.branches``). ``path``: a trace's
    points (image pixels)."""
    w = seg.cable_width_px
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    # the way it came in over the last 2 widths, and the branch it took over the next probe
    if arc[k] < 2.0 * w or arc[-1] - arc[k] < cfg.probe_widths * w:
        return []
    back = int(np.searchsorted(arc, arc[k] - 2.0 * w, side="right")) - 1
    ahead = int(np.searchsorted(arc, arc[k] + cfg.probe_widths * w))
    came_in, taken = _heading(path, back, k), _heading(path, k, min(ahead, len(path) - 1))
    x0, y0 = seg.to_work(path[k])
    radii = np.linspace(0.5, cfg.probe_widths, 12) * seg.width_work
    turns = np.radians(np.arange(-cfg.max_turn_deg, cfg.max_turn_deg + 1e-9, 5.0))
    h, wd = seg.mask.shape
    coverage = np.empty(len(turns))
    for n, turn in enumerate(turns):
        xs = np.round(x0 + math.cos(came_in + turn) * radii).astype(int)
        ys = np.round(y0 + math.sin(came_in + turn) * radii).astype(int)
        inside = (xs >= 0) & (ys >= 0) & (xs < wd) & (ys < h)
        on = np.zeros(len(radii), bool)
        on[inside] = seg.mask[ys[inside], xs[inside]] > 0
        coverage[n] = on.mean()
    # Directions on cable, away from the branch taken; each run of neighbouring ones is one
    # branch, which goes on along the middle of its best covered directions.
    ok = coverage >= cfg.min_coverage
    ok &= np.array(
        [_turn(came_in + float(t), taken) >= math.radians(cfg.min_turn_deg) for t in turns]
    )
    found: list[tuple[float, float]] = []
    n = 0
    while n < len(turns):
        if not ok[n]:
            n += 1
            continue
        end = n
        while end + 1 < len(turns) and ok[end + 1]:
            end += 1
        run = np.arange(n, end + 1)
        best = run[coverage[run] >= coverage[run].max() - 1e-9]
        found.append((float(coverage[run].max()), came_in + float(turns[best[len(best) // 2]])))
        n = end + 1
    found.sort(key=lambda f: -f[0])
    kept = [heading for _, heading in found]
    return kept[: cfg.branches]


def _ending(trace: Trace) -> int:
    """How plausible a trace's end is: at a connector of another hub 2, back at its own hub 0
    (cables run from hub to hub: it went wrong), anything else (lost, at a hub, a loop, the
    picture's edge) 1."""
    if trace.stop is StopReason.CONNECTOR:
        return 2
    return 0 if trace.stop is StopReason.OWN_HUB else 1


def _better(after: Consistency, before: Consistency, cfg: SecondTryConfig) -> bool:
    return (
        after.agreeing >= before.agreeing
        and after.untraced_share <= before.untraced_share - cfg.untraced_gain
    )


def second_tries(
    tracer: CableTracer,
    seg: CableMask,
    connectors: Sequence[Connector],
    traces: Sequence[Trace],
    points: Sequence[tuple[tuple[float, float], tuple[int, ...]]],
    points_of: Callable[[Sequence[Trace]], Sequence[tuple[tuple[float, float], tuple[int, ...]]]],
    consistency_of: Callable[[Sequence[Trace]], Consistency],
    cfg: SecondTryConfig,
) -> tuple[list[Trace], list[SecondTry]]:
    """The traces after the kept second tries, and those tries (see the module docstring).
    ``points``: the divergence points of ``traces``, each as (xy, its two traces);
    ``points_of(traces)``: those of another answer;
    ``consistency_of(traces)``: that answer's :class:`Consistency`."""
    out = list(traces)
    kept: list[SecondTry] = []
    if cfg.passes == 0 or not out:
        return out, kept
    by_id = {c.id: c for c in connectors}
    w = seg.cable_width_px
    now = consistency_of(out)
    for n in range(cfg.passes):
        kept_before = len(kept)
        for xy, involved in points if n == 0 else points_of(out):
            for t in involved:
                if out[t].stop is StopReason.CONNECTOR and not cfg.connector_ends_too:
                    continue  # it ended at a connector: tried only when asked for
                path = np.asarray(out[t].path, np.float64)
                if len(path) < 2:
                    continue
                d = np.linalg.norm(path - np.asarray(xy, np.float64), axis=1)
                k = int(np.argmin(d))
                if d[k] > 1.5 * w:
                    continue  # the point has moved off this trace (divergence.py's snap)
                for heading in other_branches(seg, path, k, cfg):
                    at = (float(path[k][0]), float(path[k][1]))
                    again = tracer.trace_on(by_id[out[t].start_connector], at, heading)
                    if _ending(again) < _ending(out[t]):
                        continue  # it ends worse than before (back at its own hub, say)
                    trial = [*out[:t], again, *out[t + 1 :]]
                    after = consistency_of(trial)
                    if _better(after, now, cfg):
                        xy_k = (float(path[k][0]), float(path[k][1]))
                        kept.append(SecondTry(t, xy_k, heading, now, after))
                        out, now = trial, after
                        break
        if len(kept) == kept_before:
            break
    if kept:
        logger.info("second tries: %d kept, %d agreeing pairs now", len(kept), now.agreeing)
    return out, kept
