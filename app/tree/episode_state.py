"""The typed values the behaviours pass each other on the blackboard (see :mod:`app.tree.keys`).

A step of an episode observes, perceives, and runs at most one primitive. What the step chose
(:class:`ActionChoice`), what it tried and could not do (:class:`Refusal`) and how it ended
(:class:`StepAction`) are kept for the episode's record; :class:`AttemptMemory` remembers
every primitive run so far, so that the tree never repeats one at the same place when the last
try there changed nothing; :class:`EpisodeEnd` says why an episode stopped.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from app.backends.backend import MotionOutcome
from app.perception.pipeline import PerceptionResult
from skills.sequence import SkillPlan


class Primitive(enum.StrEnum):
    """The interactive-perception primitives, named as in the paper's tables."""

    DECLUTTER = "declutter"
    DILATION = "dilation"
    PUSH = "push"


class EndReason(enum.StrEnum):
    """Why an episode ended."""

    #: every cable traced from connector to connector, the pairs consistent
    RESOLVED = "resolved"
    #: the traces explain the picture (next to no cable on no trace, no object hiding one),
    #: though some pairs are not resolved
    EXPLAINED = "explained"
    #: T_max steps taken
    T_MAX = "t_max"
    #: ambiguity left, but no primitive could be planned or all were tried without effect
    NO_ACTION = "no_action"
    #: the backend failed (an exception or a fault outcome): nothing more was sent
    FAULT = "fault"


@dataclass(frozen=True)
class EpisodeEnd:
    reason: EndReason
    message: str


@dataclass(frozen=True)
class Refusal:
    """A candidate the step could not act on, and why."""

    primitive: Primitive
    target_xy: tuple[float, float]
    why_not: str


@dataclass(frozen=True)
class DeclutterTarget:
    """An object to take off the cables: its grasp point in the image (pixels), the direction
    of its short side in the image, a drop point on each arm's half of the table (None where
    that half has no room), and what it hides."""

    object_id: int
    centre_xy: tuple[float, float]
    short_axis: tuple[float, float]
    short_side_px: float
    left_drop_xy: tuple[float, float] | None
    right_drop_xy: tuple[float, float] | None
    occludes: tuple[int, ...]

    def __post_init__(self) -> None:
        if self.left_drop_xy is None and self.right_drop_xy is None:
            raise ValueError(f"object {self.object_id}: a declutter target needs a drop point")

    def drop_for(self, arm: str) -> tuple[float, float]:
        """Where ``arm`` puts the object down: on its own half, else on the other's."""
        own, other = (
            (self.left_drop_xy, self.right_drop_xy)
            if arm == "left"
            else (self.right_drop_xy, self.left_drop_xy)
        )
        drop = own if own is not None else other
        assert drop is not None  # __post_init__
        return drop


@dataclass(frozen=True)
class ActionChoice:
    """The primitive a step runs: its first skill plan (checked by the gate), the targets still
    to do after it (a declutter takes one object per arm), why it was chosen, and the
    candidates that were refused before it."""

    primitive: Primitive
    target_xy: tuple[float, float]
    why: str
    plan: SkillPlan
    refusals: tuple[Refusal, ...] = ()
    more_targets: tuple[DeclutterTarget, ...] = ()


@dataclass(frozen=True)
class StepAction:
    """What a step did, for the record: the primitive (None when nothing could be done), where,
    why, the arm, its outcome, and what was refused."""

    primitive: Primitive | None
    target_xy: tuple[float, float] | None
    why: str
    arm: str | None
    outcome: MotionOutcome | None
    refusals: tuple[Refusal, ...]
    motion_s: float = 0.0


@dataclass
class Attempt:
    """A primitive that ran: where (image pixels), at which step, how it ended, and (once the
    next image has been perceived) whether it changed the traces."""

    primitive: Primitive
    target_xy: tuple[float, float]
    step: int
    ok: bool
    changed: bool | None = None


def trace_signature(result: PerceptionResult) -> tuple:
    """What "nothing changed" compares: every trace's start and end connector, how it stopped,
    and its length in units of two cable widths."""
    unit = 2.0 * max(result.cable_width_px, 1.0)
    return tuple(
        (t.start_connector, t.end_connector, t.stop.value, int(round(t.length_px / unit)))
        for t in result.traces
    )


def full_pairing(result: PerceptionResult) -> frozenset[frozenset[int]] | None:
    """The resolved pairs, as sets of two connectors, when every connector is in one; else
    None."""
    paired = result.paired_connectors
    if not result.connectors or any(c.id not in paired for c in result.connectors):
        return None
    return frozenset(frozenset(c.connectors) for c in result.cables if c.resolved)


@dataclass
class AttemptMemory:
    """Every primitive run in the episode (see :class:`Attempt`), and the pairings that
    survived one."""

    attempts: list[Attempt] = field(default_factory=list)
    #: full pairings (every connector in a resolved pair) that perception found again, the
    #: same, after a primitive ran on them (at a contact of two resolved cables, the only
    #: points such a pairing leaves): a swap there should change once the cables move, though
    #: measured it did not always (docs/MEASUREMENTS.md, "Resolved pairs can be wrong")
    confirmed: set[frozenset[frozenset[int]]] = field(default_factory=set)
    #: where objects lay (image pixels) that hid a cable and that no declutter could take off
    #: (no plan, too wide, beyond the workspace, tried too often): the explained-picture end
    #: does not wait for them
    untakeable: list[tuple[float, float]] = field(default_factory=list)
    _last_signature: tuple | None = None
    _last_pairing: frozenset[frozenset[int]] | None = None

    def observe(self, result: PerceptionResult) -> None:
        """Record the new perception: the attempts since the last one learn whether they
        changed the traces, and a full pairing seen before and after them is confirmed."""
        signature = trace_signature(result)
        ran = any(a.changed is None for a in self.attempts)
        for attempt in self.attempts:
            if attempt.changed is None:
                attempt.changed = signature != self._last_signature
        self._last_signature = signature
        pairing = full_pairing(result)
        if ran and pairing is not None and pairing == self._last_pairing:
            self.confirmed.add(pairing)
        self._last_pairing = pairing

    def record(self, primitive: Primitive, target_xy: tuple[float, float], step: int, ok: bool):
        self.attempts.append(Attempt(primitive, target_xy, step, ok))

    def near(
        self, primitive: Primitive, target_xy: tuple[float, float], radius_px: float
    ) -> list[Attempt]:
        """The runs of ``primitive`` within ``radius_px`` of ``target_xy`` (the same place)."""
        x, y = target_xy
        return [
            a
            for a in self.attempts
            if a.primitive is primitive
            and float(np.hypot(a.target_xy[0] - x, a.target_xy[1] - y)) <= radius_px
        ]

    def why_not_again(
        self,
        primitive: Primitive,
        target_xy: tuple[float, float],
        radius_px: float,
        max_attempts: int,
    ) -> str | None:
        """Why ``primitive`` must not run at ``target_xy`` again (None when it may): it ran
        within ``radius_px`` of it and changed nothing, or ran there ``max_attempts`` times."""
        near = self.near(primitive, target_xy, radius_px)
        unchanged = [a for a in near if a.changed is False]
        if unchanged:
            return f"tried here at step {unchanged[0].step} and it changed nothing"
        if len(near) >= max_attempts:
            return f"tried here {len(near)} times already"
        return None

    def count(self, primitive: Primitive) -> int:
        return sum(a.primitive is primitive for a in self.attempts)


def refused(previous: StepAction | None, refusals: Sequence[Refusal]) -> StepAction:
    """The step's record with ``refusals`` added (no primitive run yet)."""
    if previous is None:
        return StepAction(None, None, "", None, None, tuple(refusals))
    return replace(previous, refusals=previous.refusals + tuple(refusals))
