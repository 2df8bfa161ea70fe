"""The handles the tree's ``setup(**kwargs)`` gives every behaviour, taken by name."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from app.backends.gated_backend import GatedBackend
from app.errors import TraceError
from app.robot.kinematics import YumiKinematics
from skills.projection import TableProjection


class MissingHandleError(TraceError):
    """The tree was set up without a handle a behaviour needs."""


@dataclass(frozen=True)
class Handles:
    """The backend (behind the safety gate), the kinematics it keeps in step with the robot,
    and the camera's pixel <-> table map."""

    backend: GatedBackend
    kinematics: YumiKinematics
    projection: TableProjection


def take_handles(behaviour: str, kwargs: dict[str, Any]) -> Handles:
    """The handles in ``kwargs`` (``backend``, ``kinematics``, ``projection``), or a clear
    error naming what ``behaviour`` misses."""
    missing = [k for k in ("backend", "kinematics", "projection") if kwargs.get(k) is None]
    if missing:
        raise MissingHandleError(
            f"behaviour {behaviour!r} set up without {', '.join(missing)}: pass them to "
            "tree.setup(backend=..., kinematics=..., projection=...)"
        )
    if not isinstance(kwargs["backend"], GatedBackend):
        raise MissingHandleError(
            f"behaviour {behaviour!r}: the backend must sit behind the safety gate "
            "(app.backends.factory.make_backend hands out gated backends)"
        )
    return Handles(kwargs["backend"], kwargs["kinematics"], kwargs["projection"])
