"""Occlusion check: does a foreground object hide part of a cable?"""

from __future__ import annotations

import py_trees
from py_trees.common import Access, Status

from app.tree import keys


class OcclusionCheck(py_trees.behaviour.Behaviour):
    """SUCCESS with the occluding objects written when an object hides part of a traced
    cable; FAILURE when none does."""

    def __init__(self, name: str = "Occlusion check") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.PERCEPTION, access=Access.READ)
        self.bb.register_key(key=keys.OCCLUDING, access=Access.WRITE)

    def update(self) -> Status:
        objects = self.bb.get(keys.PERCEPTION).objects
        occluding = tuple(o for o in objects if o.occludes)
        self.bb.set(keys.OCCLUDING, occluding)
        self.feedback_message = f"{len(occluding)} of {len(objects)} objects hide a cable"
        return Status.SUCCESS if occluding else Status.FAILURE
