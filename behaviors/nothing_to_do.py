"""The tree's last option: ambiguity is left but nothing can be done about it."""

from __future__ import annotations

import py_trees
from py_trees.common import Access, Status

from app.tree import keys
from app.tree.action_choice import is_consistent
from app.tree.episode_state import EndReason, EpisodeEnd, refused


class NothingToDo(py_trees.behaviour.Behaviour):
    """Ends the episode (NO_ACTION) with what is left and how many candidates were refused."""

    def __init__(self, name: str = "Nothing left to try") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.PERCEPTION, access=Access.READ)
        for key in (keys.END, keys.ACTION):
            self.bb.register_key(key=key, access=Access.WRITE)

    def update(self) -> Status:
        action = refused(self.bb.get(keys.ACTION), ())
        self.bb.set(keys.ACTION, action)
        _, left = is_consistent(self.bb.get(keys.PERCEPTION))
        message = f"{left}; no primitive can be run ({len(action.refusals)} candidate(s) refused)"
        self.bb.set(keys.END, EpisodeEnd(EndReason.NO_ACTION, message))
        self.feedback_message = message
        return Status.SUCCESS
