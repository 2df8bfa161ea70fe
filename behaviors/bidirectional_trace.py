"""Bi-directional trace: perception on the step's image (a trace from every connector, pairs,
divergence points and their plans, foreground objects); or, for the ablation's baseline,
one-way tracing with its triggers."""

from __future__ import annotations

import py_trees
from py_trees.common import Access, Status

from app.config import PerceptionConfig
from app.errors import TraceError
from app.perception.draw_pool import IN_PROCESS, DrawPool
from app.perception.pipeline import perceive
from app.tree import keys
from app.tree.episode_state import AttemptMemory, EndReason, EpisodeEnd


class BidirectionalTrace(py_trees.behaviour.Behaviour):
    """Writes the perception result, and tells the attempt memory what the last primitive
    changed. Uses the image alone. The tree's setup may hand it ``draws``, the pool that
    traces each picture's redraws (:mod:`app.perception.draw_pool`; else one after another)."""

    def __init__(
        self, cfg: PerceptionConfig, method: str = "trace", name: str = "Bi-directional trace"
    ) -> None:
        super().__init__(name)
        self.cfg = cfg
        self.method = method
        self.draws: DrawPool = IN_PROCESS
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.IMAGE, access=Access.READ)
        for key in (keys.PERCEPTION, keys.MEMORY, keys.END):
            self.bb.register_key(key=key, access=Access.WRITE)

    def setup(self, **kwargs) -> None:
        self.draws = kwargs.get("draws", IN_PROCESS)

    def update(self) -> Status:
        try:
            result = perceive(
                self.bb.get(keys.IMAGE), self.cfg, method=self.method, draws=self.draws
            )
        except TraceError as exc:
            self.bb.set(keys.END, EpisodeEnd(EndReason.FAULT, f"perception failed: {exc}"))
            self.feedback_message = str(exc)
            return Status.FAILURE
        if not self.bb.exists(keys.MEMORY):
            self.bb.set(keys.MEMORY, AttemptMemory())
        self.bb.get(keys.MEMORY).observe(result)
        self.bb.set(keys.PERCEPTION, result)
        resolved = sum(c.resolved for c in result.cables)
        self.feedback_message = (
            f"{len(result.connectors)} connectors, {resolved} resolved pairs, "
            f"{len(result.divergence_points)} divergence points, {len(result.objects)} objects"
        )
        return Status.SUCCESS
