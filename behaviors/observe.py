"""Observe: a new step begins with an image from the overhead camera (arms out of view)."""

from __future__ import annotations

import logging

import py_trees
from py_trees.common import Access, Status

from app.errors import TraceError
from app.tree import keys
from app.tree.episode_state import EndReason, EpisodeEnd
from behaviors.handles import take_handles

log = logging.getLogger(__name__)


class Observe(py_trees.behaviour.Behaviour):
    """Captures the image, counts the step, clears the last step's choice and record. A
    camera or backend failure ends the episode (FAULT)."""

    def __init__(self, name: str = "Observe") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.STEP, keys.IMAGE, keys.END, keys.CHOICE, keys.ACTION):
            self.bb.register_key(key=key, access=Access.WRITE)

    def setup(self, **kwargs) -> None:
        self.handles = take_handles(self.name, kwargs)

    def update(self) -> Status:
        step = self.bb.get(keys.STEP) + 1 if self.bb.exists(keys.STEP) else 0
        try:
            image = self.handles.backend.capture_image()
        except TraceError as exc:
            self.bb.set(keys.END, EpisodeEnd(EndReason.FAULT, f"no image: {exc}"))
            self.feedback_message = f"no image: {exc}"
            return Status.FAILURE
        self.bb.set(keys.STEP, step)
        self.bb.set(keys.IMAGE, image)
        self.bb.set(keys.CHOICE, None)
        self.bb.set(keys.ACTION, None)
        self.feedback_message = f"step {step}: {image.shape[1]}x{image.shape[0]} image"
        log.info("step %d: observed a %dx%d image", step, image.shape[1], image.shape[0])
        return Status.SUCCESS
