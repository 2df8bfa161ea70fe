"""The single-cable tracer: follow one cable from a connector by geometric continuity.

A cable is smooth: its heading changes slowly and its curvature even more so. At each step the
tracer tests candidate headings within ``max_turn_deg`` of the current one; each look-ahead
arc (bending on with the current curvature) is scored by how much of it lies on the cable
mask, less a cost for the turn, less a cost when the candidate's line also runs backwards,
through the current point, along cable that is not the stretch just traced (that is another
cable crossing straight through, not the continuation of ours). Then:

* where the cross-section has one cable's width, the step is recentred on the cable;
* where it is about two widths (two cables side by side) the trace keeps to its lane;
* where it is wider (a crossing, a loop) it does not recentre and bends more reluctantly, so
  that it goes straight through crossings;
* where another cable comes near, the learned junction guide (when it is on) adds its
  log-probability of each heading, its answer mixed with the one it gave a step before;
* short gaps (a few cable widths) are bridged along the predicted heading, bends sharper than
  one step allows are found by a wider, shorter search, and a hairpin by a search all round
  that looks away from the stretch just traced.

A trace stops at another connector, inside a hub, at the image edge, when the cable is lost,
when it comes back to a place it passed at the same heading more than ``max_revisits`` times,
or when it grows longer than all the cable in the mask: every trace ends.

All geometry runs at the segmentation's working scale; the result is in image pixels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from app.config import TracerConfig
from app.perception.junction_model import (
    HEADING_BINS_DEG,
    HISTORY_WIDTHS,
    JunctionCropper,
    JunctionModel,
)
from app.perception.segmentation import CableMask
from app.perception.types import Connector, StopReason, Trace

_TWO_PI = 2.0 * math.pi
_HEADING_BINS = 8
#: The junction guide's answers remembered per image, at most (a few per step of every trace).
_GUIDE_MEMORY = 200_000


def _wrap(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return (a + math.pi) % _TWO_PI - math.pi


@dataclass(frozen=True)
class _StepChoice:
    heading: float
    coverage: float


@dataclass(frozen=True)
class _GuideAnswer:
    """What the junction guide said at one step: the probability of each heading bin
    (relative to the trace's heading there), and the step (the trace's point count)."""

    heading: float
    probabilities: np.ndarray
    step: int


class CableTracer:
    """Traces cables over one segmented image. Build once per image, call :meth:`trace` per
    connector."""

    def __init__(
        self,
        seg: CableMask,
        connectors: Sequence[Connector],
        hub_labels: np.ndarray,
        arrival_labels: np.ndarray,
        cfg: TracerConfig,
        guide: JunctionModel | None = None,
    ) -> None:
        self._seg = seg
        self._mask = seg.mask
        self._h, self._w = seg.mask.shape
        self._hub_labels = hub_labels
        self._arrival = arrival_labels
        self._cfg = cfg
        self._connectors = list(connectors)
        w = max(seg.width_work, 1.0)
        self._width = w
        self._step = cfg.step_widths * w
        self._deltas = np.radians(np.linspace(-cfg.max_turn_deg, cfg.max_turn_deg, cfg.n_headings))
        n_samples = max(4, int(round(cfg.lookahead_widths * w / 1.0)))
        self._ray_r = np.linspace(0.5 * self._step, cfg.lookahead_widths * w, n_samples)
        self._ray_weight = np.linspace(1.0, 0.5, n_samples)
        self._ray_weight /= self._ray_weight.sum()
        # The through-line test: how far back, and what counts as the stretch we came on.
        self._back_r = np.linspace(1.0 * w, 4.0 * w, 7)
        self._back_weight = np.full(len(self._back_r), 1.0 / len(self._back_r))
        self._own_radius = max(1, int(round(0.7 * w)))
        self._recent_points = max(2, int(6.0 * w / self._step))
        self._through_penalty = cfg.through_line_penalty
        # The sharp-bend search: wider turns, a shorter look-ahead.
        self._wide_deltas = np.radians(np.arange(-100.0, 100.1, 5.0))
        n_short = max(3, int(round(1.5 * w)))
        self._short_r = np.linspace(0.5 * self._step, 1.5 * w, n_short)
        self._short_weight = np.full(n_short, 1.0 / n_short)
        half = (cfg.junction_width_ratio + 0.75) * w
        self._profile = np.arange(-half, half + 1e-9, 0.5)
        self._centre_index = int(np.argmin(np.abs(self._profile)))
        # Padding as wide as the longest probe (gap bridging, recovery, cross-sections).
        self._pad = int(math.ceil((cfg.max_gap_widths + 3.0 + cfg.lookahead_widths) * w)) + 4
        padded = np.pad(self._mask > 0, self._pad)
        self._stride = padded.shape[1]
        # The image's mask, and the one this trace reads: the same, less the plugs closed to it
        # (see :meth:`trace`).
        self._flat_image = padded.ravel()
        self._flat = self._flat_image
        self._guide = guide if cfg.junction_guide_weight > 0.0 else None
        self._cropper = (
            JunctionCropper(seg.gray_work, seg.mask, seg.polarity, seg.contrast, w)
            if self._guide is not None
            else None
        )
        self._history_points = int(math.ceil(HISTORY_WIDTHS * w / self._step)) + 2
        self.guided_steps = 0
        self._guide_answers: dict[tuple, np.ndarray] = {}
        self._guide_before: _GuideAnswer | None = None
        cable_length = float(self._mask.sum()) / w
        self._max_steps = int(cfg.max_length_factor * cable_length / self._step) + 50

    # -- sampling -------------------------------------------------------------------------
    def _flat_index(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Indices into the padded, flattened mask of (rounded) working coordinates."""
        # Every coordinate plus the padding is positive: truncating x + 0.5 rounds it.
        p = self._pad + 0.5
        return (ys + p).astype(np.intp) * self._stride + (xs + p).astype(np.intp)

    def _on_mask(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Mask lookup at (rounded) working coordinates; the padded border reads as no cable.

        Every probe lies within ``self._pad`` of a point inside the image, so no bounds check
        is needed."""
        return self._flat.take(self._flat_index(xs, ys))

    def _inside(self, x: float, y: float) -> bool:
        return -0.5 <= x <= self._w - 0.5 and -0.5 <= y <= self._h - 0.5

    def _best_heading(
        self,
        x: float,
        y: float,
        heading: float,
        curvature: float,
        bend_weight: float,
        sharp: bool = False,
        own: np.ndarray | None = None,
        own_since: int = 1,
        prior: np.ndarray | None = None,
    ) -> _StepChoice:
        """The best next heading. Each candidate turns by delta now, then bends on with the
        current curvature; its look-ahead arc is scored by how much of it lies on cable, less
        a cost for the turn. With ``recent`` (the points just traced), a candidate is also
        marked down when its line runs on backwards, through here, along cable that is not
        the stretch the trace just came along (``own``: the flat padded grid holding, for each
        place, the number of the last point that passed it; those from ``own_since`` on are
        recent): that is another cable crossing straight through."""
        deltas, r, weight = (
            (self._wide_deltas, self._short_r, self._short_weight)
            if sharp
            else (self._deltas, self._ray_r, self._ray_weight)
        )
        phi0 = heading + deltas  # heading right after the turn
        c, s = np.cos(phi0)[:, None], np.sin(phi0)[:, None]
        k = 0.0 if sharp else curvature
        # The arc in the candidate's own frame (along, left), then turned onto each candidate.
        if abs(k) < 1e-4:
            xs = x + c * r
            ys = y + s * r
        else:
            along = np.sin(k * r) / k
            left = (1.0 - np.cos(k * r)) / k
            xs = x + c * along - s * left
            ys = y + s * along + c * left
        coverage = self._on_mask(xs, ys) @ weight
        score = coverage - bend_weight * deltas * deltas
        if own is not None and self._through_penalty > 0.0:
            idx = self._flat_index(x - c * self._back_r, y - s * self._back_r)
            foreign = self._flat.take(idx) & (own.take(idx) < own_since)
            score -= self._through_penalty * (foreign @ self._back_weight)
        if prior is not None and not sharp:
            score = score + prior
        i = int(np.argmax(score))
        # The heading of the chord over the first step, so that the step follows the arc.
        return _StepChoice(float(phi0[i] + 0.5 * k * self._step), float(coverage[i]))

    def _crowded_ahead(self, x: float, y: float, heading: float) -> bool:
        """Another cable comes near: the cross-section one and a half or three widths ahead
        is wider than one cable (or there is none: the cable bends away or is crossed)."""
        limit = self._cfg.junction_width_ratio * self._width
        for d in (1.5 * self._width, 3.0 * self._width):
            section = self._cross_section(
                x + d * math.cos(heading), y + d * math.sin(heading), heading
            )
            if section is not None and section[1] > limit:
                return True
        return False

    def _guide_prior(self, x: float, y: float, heading: float, points: list) -> np.ndarray:
        """The junction guide's weighted log-probability of each candidate turn."""
        history = np.array(points[-self._history_points :], np.float64)
        # The guide's answer depends only on the point, the heading and the history: a trace
        # run again over the same steps (a second try, a retrace with a plug closed) asks
        # the same questions, answered from memory.
        key = (x, y, heading, history.tobytes())
        p = self._guide_answers.get(key)
        if p is None:
            p = self._guide.probabilities(self._cropper.crop((x, y), heading, history))
            if len(self._guide_answers) >= _GUIDE_MEMORY:
                self._guide_answers.clear()
            self._guide_answers[key] = p
        step = len(points)
        mixed = self._with_answer_before(p, heading, step)
        self._guide_before = _GuideAnswer(heading, p, step)
        q = np.interp(np.degrees(self._deltas), HEADING_BINS_DEG, mixed)
        self.guided_steps += 1
        return self._cfg.junction_guide_weight * np.log(q + 1e-3)

    def _with_answer_before(self, p: np.ndarray, heading: float, step: int) -> np.ndarray:
        """``p`` mixed with the guide's own answer at the step before, when it was asked
        there too (``junction_guide_smoothing`` of that one): a single stray answer then turns
        the trace less. That answer's bins are relative to the heading then, so it is read at
        the same directions on the table."""
        share = self._cfg.junction_guide_smoothing
        before = self._guide_before
        if share <= 0.0 or before is None or before.step != step - 1:
            return p
        shift = math.degrees(_wrap(heading - before.heading))
        there = np.interp(
            HEADING_BINS_DEG + shift, HEADING_BINS_DEG, before.probabilities, left=0.0, right=0.0
        )
        return (1.0 - share) * p + share * there

    def _dead_end_ahead(self, x: float, y: float, heading: float) -> bool:
        """No cable straight ahead (within 10 degrees), over the next two widths."""
        angles = heading + np.radians(np.array([-10.0, 0.0, 10.0]))
        r = self._short_r
        on = self._on_mask(x + np.outer(np.cos(angles), r), y + np.outer(np.sin(angles), r))
        return bool(on.mean(axis=1).max() < 0.5)

    def _turn_in_wedge(self, x: float, y: float, heading: float):
        """At a dead end: is it the tip of a hairpin so tight that its two legs touch (a
        wedge of cable wider than one, behind the tip)? Then the point on the other leg beside
        us and the reversed heading; else None."""
        w = self._width
        nx, ny = -math.sin(heading), math.cos(heading)
        targets = []
        for d in (1.0 * w, 2.0 * w, 3.0 * w):
            cx = x - d * math.cos(heading)
            cy = y - d * math.sin(heading)
            section = self._cross_section(cx, cy, heading)
            if section is None:
                return None
            centre, width = section
            if not (1.4 * w <= width <= 2.6 * w):
                return None  # one cable (a plain dead end) or a wide crossing
            lo, hi = centre - 0.5 * width, centre + 0.5 * width
            # We run along one side of the wedge; the other leg is along the other side.
            targets.append(lo + 0.5 * w if abs(lo) > abs(hi) else hi - 0.5 * w)
        target = float(np.mean(targets))
        if abs(target) < 0.5 * w:
            return None
        px = x - 1.0 * w * math.cos(heading) + target * nx
        py = y - 1.0 * w * math.sin(heading) + target * ny
        return px, py, _wrap(heading + math.pi)

    def _recover(self, x: float, y: float, heading: float, recent: np.ndarray) -> float | None:
        """After losing the cable: is there a hairpin? The continuation may point almost
        backwards, beside the stretch just traced; look all round, away from that stretch."""
        w = self._width
        angles = heading + np.radians(np.arange(-175.0, 176.0, 5.0))
        r = np.linspace(0.75 * w, 2.5 * w, 6)
        xs = x + np.outer(np.cos(angles), r)
        ys = y + np.outer(np.sin(angles), r)
        ok = self._on_mask(xs, ys).mean(axis=1) >= 0.85
        if len(recent) and ok.any():
            # The far end of each ray must not lie on the cable just traced.
            ends = np.stack([xs[:, -1], ys[:, -1]], axis=1)
            d = np.min(np.linalg.norm(ends[:, None, :] - recent[None, :, :], axis=2), axis=1)
            ok &= d > 0.9 * w
        if not ok.any():
            return None
        turns = np.abs(angles - heading)
        return float(angles[np.flatnonzero(ok)[np.argmin(turns[ok])]])

    def _cross_section(self, x: float, y: float, heading: float) -> tuple[float, float] | None:
        """(offset of the cable's centre along the normal, cable width there), or None when
        no cable is under the point."""
        nx, ny = -math.sin(heading), math.cos(heading)
        on = self._on_mask(x + nx * self._profile, y + ny * self._profile)
        c = self._centre_index
        if not on[c]:
            hits = np.flatnonzero(on)
            if len(hits) == 0:
                return None
            c = int(hits[np.argmin(np.abs(hits - self._centre_index))])
        # The run of cable pixels through c.
        lo = c
        while lo > 0 and on[lo - 1]:
            lo -= 1
        hi = c
        while hi < len(on) - 1 and on[hi + 1]:
            hi += 1
        offset = 0.5 * (self._profile[lo] + self._profile[hi])
        width = self._profile[hi] - self._profile[lo] + 0.5
        if lo == 0 or hi == len(on) - 1:
            width = math.inf  # the run leaves the profile: wider than any single cable
        return float(offset), float(width)

    def _bridge_gap(self, x: float, y: float, predicted: float) -> tuple[float, float] | None:
        """The nearest point ahead, across a short gap, where the cable continues."""
        w = self._width
        max_gap = self._cfg.max_gap_widths * w
        if max_gap <= self._step:
            return None
        dists = np.arange(self._step, max_gap + 1e-9, 0.5 * w)
        angles = predicted + np.radians(np.array([0.0, -8.0, 8.0, -16.0, 16.0]))
        for d in dists:
            xs = x + d * np.cos(angles)
            ys = y + d * np.sin(angles)
            hits = self._on_mask(xs, ys)
            for k in np.flatnonzero(hits):
                # The cable must go on beyond the landing point, roughly the same way.
                a = angles[k]
                r = np.linspace(0.5 * w, 2.0 * w, 4)
                ahead = self._on_mask(xs[k] + r * math.cos(a), ys[k] + r * math.sin(a))
                if ahead.mean() >= 0.75:
                    return float(xs[k]), float(ys[k])
        return None

    def _initial_heading(self, x: float, y: float) -> float | None:
        """For a start point without a known heading: the direction with the longest run of
        cable from the point."""
        angles = np.radians(np.arange(0.0, 360.0, 5.0))
        r = np.arange(1.0, 4.0 * self._width, 1.0)
        on = self._on_mask(x + np.outer(np.cos(angles), r), y + np.outer(np.sin(angles), r))
        run = np.argmin(np.concatenate([on, np.zeros((len(angles), 1), bool)], axis=1), axis=1)
        if run.max() < 0.5 * len(r):
            return None
        best = np.flatnonzero(run == run.max())
        # Several directions tie (a wide stretch of cable): take the middle of the widest group.
        return float(angles[best[len(best) // 2]])

    def _snap_to_cable(self, x: float, y: float) -> tuple[float, float] | None:
        """The nearest cable pixel within ``start_snap_widths``, or None. A start at a
        connector may lie on a plug the mask does not hold (a grey plug on a light table),
        about a plug's length (1.5 cm) from where the cable begins."""
        r = int(math.ceil(self._cfg.start_snap_widths * self._width))
        x0, y0 = max(0, int(x) - r), max(0, int(y) - r)
        win = self._mask[y0 : int(y) + r + 1, x0 : int(x) + r + 1]
        ys, xs = np.nonzero(win)
        if len(xs) == 0:
            return None
        d = (xs + x0 - x) ** 2 + (ys + y0 - y) ** 2
        i = int(np.argmin(d))
        if d[i] > r * r:
            return None
        return float(xs[i] + x0), float(ys[i] + y0)

    # -- the trace ------------------------------------------------------------------------
    def trace(self, connector: Connector) -> Trace:
        """Trace the cable that starts at ``connector``.

        Cables run from hub to hub: a trace that ends at another plug of its own hub took a
        wrong turn. Where it did so soon after its start (within ``own_hub_retry_widths`` of
        trace), its cable most likely curled past the mouth of the plug beside its own and
        the trace turned into that plug. Such a trace is traced again with that plug closed
        (neither cable to follow nor a place to arrive), up to ``own_hub_retries`` times,
        each closing one more; a retrace is kept only when it reaches a connector on another
        hub. (A long trace back at its own hub has followed another cable back to that
        cable's plug: closing the plug only loses it there.)"""
        return self.trace_on(connector, None, 0.0)

    def trace_on(
        self, connector: Connector, at_xy: tuple[float, float] | None, heading: float
    ) -> Trace:
        """The trace from ``connector``, turned onto ``heading`` (radians, image axes) where it
        first comes within a step of ``at_xy`` (image pixels; a point it passes), and going
        on from there as always; with ``at_xy`` None, :meth:`trace` itself. Up to there it is
        the trace step for step (the tracer is deterministic), so it goes on with all its
        state: curvature, the guide's answers, the places it has been. A trace back at its
        own hub is traced again as :meth:`trace` says."""
        first = self._trace_once(connector, at_xy, heading, ())
        if self._cfg.same_hub_pairs:
            return first
        closed: list[int] = []
        result = first
        while (
            result.stop is StopReason.OWN_HUB
            and result.end_connector is not None
            and result.end_connector not in closed
            and len(closed) < self._cfg.own_hub_retries
            and result.length_px <= self._cfg.own_hub_retry_widths * self._seg.cable_width_px
        ):
            closed.append(result.end_connector)
            result = self._trace_once(connector, at_xy, heading, tuple(closed))
            if result.stop is StopReason.CONNECTOR:
                return result
        return first

    def _trace_once(
        self,
        connector: Connector,
        at_xy: tuple[float, float] | None,
        heading: float,
        closed: tuple[int, ...],
    ) -> Trace:
        """:meth:`trace_on` once, with the plugs of the connectors ``closed`` taken out of
        the mask this trace reads and out of the places it can arrive."""
        self._flat = self._closed_mask(closed) if closed else self._flat_image
        try:
            return self._start(connector, at_xy, heading, frozenset(closed))
        finally:
            self._flat = self._flat_image

    def _closed_mask(self, closed: Sequence[int]) -> np.ndarray:
        """The padded flat mask with each closed connector's plug cleared: the stretch from
        the connector to its exit (a disc of a width round the connector where it has no
        plug), a cable width wide."""
        grid = self._flat_image.reshape(-1, self._stride).copy().view(np.uint8)
        p = self._pad
        w = max(1, int(round(self._width)))
        for j in closed:
            c = self._connectors[j]
            a = np.round(self._seg.to_work(np.array(c.xy))).astype(int) + p
            if c.exit_xy is None:
                cv2.circle(grid, (int(a[0]), int(a[1])), w, 0, -1)
            else:
                b = np.round(self._seg.to_work(np.array(c.exit_xy))).astype(int) + p
                cv2.line(grid, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 0, w)
        return grid.view(bool).reshape(-1)

    def _start(
        self,
        connector: Connector,
        at_xy: tuple[float, float] | None,
        heading: float,
        closed: frozenset[int],
    ) -> Trace:
        self._guide_before = None
        turn_at = None if at_xy is None else self._seg.to_work(np.asarray(at_xy, np.float64))
        start_xy = tuple(float(v) for v in self._seg.to_work(np.array(connector.xy)))
        points = [start_xy]
        if connector.exit_xy is not None:
            x, y = (float(v) for v in self._seg.to_work(np.array(connector.exit_xy)))
            points.append((x, y))
        else:
            x, y = start_xy
            if not self._on_mask(np.array([x]), np.array([y]))[0]:
                snapped = self._snap_to_cable(x, y)
                if snapped is None:
                    return self._result(connector, points, StopReason.NOT_ON_CABLE, None)
                x, y = snapped
                points.append((x, y))
        start_heading = connector.heading_rad
        if start_heading is None:
            start_heading = self._initial_heading(x, y)
            if start_heading is None:
                return self._result(connector, points, StopReason.NOT_ON_CABLE, None)
        return self._follow(connector, points, x, y, start_heading, turn_at, heading, closed)

    def _follow(
        self,
        connector: Connector,
        points: list[tuple[float, float]],
        x: float,
        y: float,
        heading: float,
        turn_at: np.ndarray | None,
        turn_heading: float,
        closed: frozenset[int],
    ) -> Trace:
        """Go on from (x, y) along ``heading`` (working coordinates), the trace so far being
        ``points``, until the trace stops; where it first comes within a step of ``turn_at``
        (working coordinates, or None), its next step goes along ``turn_heading``. The trace
        does not arrive at the connectors ``closed``."""
        cfg = self._cfg
        w = self._width
        travelled = 0.0
        curvature = 0.0
        visits: dict[tuple[int, int, int], int] = {}
        last_key: tuple[int, int, int] | None = None
        arrive = cfg.arrive_radius_widths * w
        # A cable is much longer than the spacing of a hub's plugs: a trace cannot end at a
        # connector right after it set out (it would be a jump to the neighbouring plug).
        min_travel = max(2.0 * arrive, cfg.min_cable_widths * w)
        in_junction_prev = False
        # Where this trace has been, on the padded grid of the mask.
        own = np.zeros((len(self._flat) // self._stride, self._stride), np.int32)
        own_flat = own.reshape(-1)
        marked = 0
        # Turned onto the other branch, the trace goes straight along it for as far back as
        # the through-line test looks (it would take that branch for a crossing cable and turn
        # back onto the one it came along).
        turned_until = -1.0
        for _ in range(self._max_steps):
            if turn_at is not None and math.hypot(x - turn_at[0], y - turn_at[1]) <= self._step:
                heading, curvature, turn_at = turn_heading, 0.0, None
                turned_until = travelled + float(self._back_r[-1])
            predicted = heading + 0.5 * curvature * self._step
            bend = cfg.bend_weight * (4.0 if in_junction_prev else 1.0)
            for n in range(marked, len(points)):
                self._mark(own, *points[n], n + 1)
            marked = len(points)
            since = max(1, marked - self._recent_points)
            prior = None
            # The guide reads the last HISTORY_WIDTHS of the trace: it is asked only once the
            # trace is that long (at a hub, cables leave their plugs side by side).
            guide_ready = self._guide is not None and travelled >= HISTORY_WIDTHS * w
            if travelled < turned_until:
                choice = _StepChoice(heading, 1.0)
            else:
                if guide_ready and (in_junction_prev or self._crowded_ahead(x, y, heading)):
                    prior = self._guide_prior(x, y, heading, points)
                choice = self._best_heading(
                    x, y, heading, curvature, bend, own=own_flat, own_since=since, prior=prior
                )
            if choice.coverage < cfg.min_coverage:
                # A bend sharper than one step allows (a tight loop, a cable leaving its plug).
                sharp = self._best_heading(
                    x, y, heading, curvature, 0.1 * cfg.bend_weight, sharp=True
                )
                if sharp.coverage >= 0.9:
                    choice = sharp
            kinked = abs(_wrap(choice.heading - heading)) > math.radians(20.0)
            dead_end = choice.coverage < cfg.min_coverage or (
                kinked and self._dead_end_ahead(x, y, heading)
            )
            if dead_end and self._bridge_gap(x, y, predicted) is None:
                turn = self._turn_in_wedge(x, y, heading)
                if turn is not None:
                    # The needle-sharp tip of a hairpin: carry on down its other leg.
                    x, y, heading = turn
                    points.append((x, y))
                    curvature = 0.0
                    in_junction_prev = False
                    continue
            if choice.coverage < cfg.min_coverage and self._bridge_gap(x, y, predicted) is None:
                recent = np.array(points[-int(8 * w / self._step) - 1 :], np.float64)
                back = self._recover(x, y, heading, recent)
                if back is not None:
                    choice = _StepChoice(back, 1.0)
                    curvature = 0.0
            if choice.coverage >= cfg.min_coverage:
                nx = x + self._step * math.cos(choice.heading)
                ny = y + self._step * math.sin(choice.heading)
            else:
                landing = self._bridge_gap(x, y, predicted)
                if landing is None:
                    # Lost right at the border, heading out: the cable leaves the picture.
                    ahead_x = x + 2.0 * w * math.cos(heading)
                    ahead_y = y + 2.0 * w * math.sin(heading)
                    reason = (
                        StopReason.LOST
                        if self._inside(ahead_x, ahead_y)
                        else (StopReason.IMAGE_EDGE)
                    )
                    return self._result(connector, points, reason, None)
                nx, ny = landing
            section = self._cross_section(nx, ny, choice.heading)
            in_junction = section is None or section[1] > cfg.junction_width_ratio * w
            if section is not None:
                centre, width = section
                target = None
                if not in_junction:
                    target = centre  # one cable: its centre
                elif width <= cfg.lane_width_ratio * w:
                    # Two cables side by side: keep to the lane we are in.
                    lanes = (centre - 0.5 * (width - w), centre + 0.5 * (width - w))
                    target = min(lanes, key=abs)
                if target is not None:
                    off = cfg.recentre_gain * target
                    nx += -math.sin(choice.heading) * off
                    ny += math.cos(choice.heading) * off
            if not self._inside(nx, ny):
                return self._result(connector, points, StopReason.IMAGE_EDGE, None)
            moved = math.hypot(nx - x, ny - y)
            new_heading = math.atan2(ny - y, nx - x)
            turn = _wrap(new_heading - heading)
            if in_junction:
                curvature *= 0.9
            else:
                m = cfg.curvature_memory
                curvature = m * curvature + (1.0 - m) * turn / max(moved, 1e-6)
                curvature = max(-1.0 / w, min(1.0 / w, curvature))
            heading = new_heading
            x, y = nx, ny
            travelled += moved
            points.append((x, y))
            in_junction_prev = in_junction

            # Arrived at another connector?
            if travelled > min_travel:
                j = self._label_at(self._arrival, x, y)
                if j >= 0 and j != connector.id and j not in closed:
                    if self._same_hub(connector, j) and not cfg.same_hub_pairs:
                        # Cables run from hub to hub: back at its own hub, the trace went wrong.
                        return self._result(connector, points, StopReason.OWN_HUB, j)
                    return self._result(connector, points, StopReason.CONNECTOR, j)
                hub = self._label_at(self._hub_labels, x, y)
                if hub >= 0:
                    return self._result(connector, points, StopReason.HUB, None)
            key = (int(x // w), int(y // w), int((heading % _TWO_PI) / _TWO_PI * _HEADING_BINS))
            if key != last_key:  # count passes through a place, not steps inside it
                visits[key] = visits.get(key, 0) + 1
                if visits[key] > cfg.max_revisits:
                    return self._result(connector, points, StopReason.LOOP, None)
                last_key = key
        return self._result(connector, points, StopReason.MAX_LENGTH, None)

    def _same_hub(self, connector: Connector, other: int) -> bool:
        hub = connector.hub
        return hub is not None and self._connectors[other].hub == hub

    def _mark(self, own: np.ndarray, x: float, y: float, n: int) -> None:
        """Record that point ``n`` of the trace is at (x, y) (working coordinates)."""
        p = self._pad
        cv2.circle(own, (int(round(x)) + p, int(round(y)) + p), self._own_radius, n, -1)

    def _label_at(self, labels: np.ndarray, x: float, y: float) -> int:
        """The label (0-based; -1 for none) of a label image at a point."""
        xi, yi = int(round(x)), int(round(y))
        if 0 <= xi < self._w and 0 <= yi < self._h:
            return int(labels[yi, xi]) - 1
        return -1

    def _result(self, connector, points, stop: StopReason, end: int | None) -> Trace:
        work = np.array(points, np.float64).reshape(-1, 2)
        path = self._seg.to_image(work)
        path[0] = connector.xy
        if end is not None:
            # Through the partner's plug (if any) to the partner itself.
            partner = self._connectors[end]
            tail = [partner.exit_xy] if partner.exit_xy is not None else []
            path = np.concatenate([path, np.array([*tail, partner.xy], np.float64)])
        return Trace(
            start_connector=connector.id,
            path=densify(path, max_spacing_px=3.0),
            stop=stop,
            end_connector=end,
        )


def densify(path: np.ndarray, max_spacing_px: float) -> np.ndarray:
    """Insert points on each segment so that consecutive points are at most ``max_spacing_px``
    apart (the contract's "points at most a few pixels apart")."""
    if len(path) < 2:
        return path
    seg = np.diff(path, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / max_spacing_px)).astype(int)
    parts = [path[i] + seg[i] * (np.arange(n[i])[:, None] / n[i]) for i in range(len(seg))]
    parts.append(path[-1:])
    return np.concatenate(parts, axis=0)
