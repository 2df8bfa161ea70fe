"""Terminate check: the episode ends when every cable is resolved and consistent, when the
traces explain the picture (next to no cable on no trace, no object hiding one; from
``explained_from_step`` on), or at T_max."""

from __future__ import annotations

import py_trees
from py_trees.common import Access, Status

from app.tree import keys
from app.tree.action_choice import is_consistent, is_explained
from app.tree.episode_state import EndReason, EpisodeEnd
from app.tree.tree_config import TreeConfig


class TerminateCheck(py_trees.behaviour.Behaviour):
    """SUCCESS (the episode's end written) when done; FAILURE when the tree must act."""

    def __init__(self, cfg: TreeConfig, name: str = "Terminate check") -> None:
        super().__init__(name)
        self.cfg = cfg
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.STEP, access=Access.READ)
        self.bb.register_key(key=keys.PERCEPTION, access=Access.READ)
        self.bb.register_key(key=keys.MEMORY, access=Access.READ)
        self.bb.register_key(key=keys.END, access=Access.WRITE)

    def update(self) -> Status:
        memory = self.bb.get(keys.MEMORY) if self.bb.exists(keys.MEMORY) else None
        confirmed = memory.confirmed if memory is not None else ()
        result = self.bb.get(keys.PERCEPTION)
        done, why = is_consistent(result, confirmed)
        explained, because = is_explained(
            result,
            self.cfg.explained_max_untraced_share,
            memory.untakeable if memory is not None else (),
            self.cfg.same_place_widths * max(result.cable_width_px, 1.0),
        )
        step = self.bb.get(keys.STEP)
        if explained and step < self.cfg.explained_from_step:
            explained = False
            why = (
                f"{why}; the traces explain the picture, but that end applies from step "
                f"{self.cfg.explained_from_step} on"
            )
        if done:
            self.bb.set(keys.END, EpisodeEnd(EndReason.RESOLVED, why))
        elif explained:
            self.bb.set(keys.END, EpisodeEnd(EndReason.EXPLAINED, because))
        elif step >= self.cfg.max_steps:
            message = f"T_max = {self.cfg.max_steps} steps reached; {why}"
            self.bb.set(keys.END, EpisodeEnd(EndReason.T_MAX, message))
        else:
            self.feedback_message = why
            return Status.FAILURE
        self.feedback_message = self.bb.get(keys.END).message
        return Status.SUCCESS
