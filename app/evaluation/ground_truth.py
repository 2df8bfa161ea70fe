"""Typed, validated loading of scene ground truth (CONTRACTS.md §2) and of predicted paths (§1).

Only evaluation reads ground truth. Every check names the file and the field that broke the
contract, in one line, through :class:`app.errors.GroundTruthError`. Unknown fields (for example
``objects``, ``crossing_points`` or ``tangential_made`` written by other renderers) are ignored.

Required §2 fields: ``width``, ``height``, ``px_per_cm``, ``cable_width_px``, ``cables`` (each
with ``id``, ``path``, ``connectors``, ``length_px``), ``hubs``, ``crossings`` and
``tangential_crossings``. ``tier`` and ``seed`` may be ``null`` or absent.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import GroundTruthError

logger = logging.getLogger(__name__)

_LENGTH_MISMATCH_WARN = 0.02
"""Relative gap between ``length_px`` and the path's own arc length above which we warn."""

Point = tuple[float, float]


@dataclass(frozen=True)
class TrueCable:
    """One true cable: its centreline from its first connector to its second."""

    id: int
    path: np.ndarray
    """(N, 2) float array of [x, y] image points, N >= 2, ordered first connector -> second."""
    connectors: tuple[Point, Point]
    length_px: float
    """Length as written in the file (the metric recomputes it from ``path``)."""


@dataclass(frozen=True)
class SceneGroundTruth:
    """The ground truth of one rendered scene (CONTRACTS.md §2)."""

    width: int
    height: int
    px_per_cm: float
    cable_width_px: float
    cables: tuple[TrueCable, ...]
    hubs: tuple[tuple[float, float, float, float], ...]
    crossings: int
    tangential_crossings: int
    tier: int | None
    seed: int | None

    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> SceneGroundTruth:
        """Validate a decoded §2 document and build the typed value.

        Args:
            d: the decoded JSON object.
            source: what to name in error messages (usually the file path).

        Raises:
            GroundTruthError: a required field is missing or has the wrong type or value.
        """
        if not isinstance(d, dict):
            raise GroundTruthError(f"{source}: the top level must be a JSON object, got {_kind(d)}")
        width = _positive_int(_require(d, "width", source), "width", source)
        height = _positive_int(_require(d, "height", source), "height", source)
        px_per_cm = _positive_float(_require(d, "px_per_cm", source), "px_per_cm", source)
        cable_width_px = _positive_float(
            _require(d, "cable_width_px", source), "cable_width_px", source
        )
        raw_cables = _require(d, "cables", source)
        if not isinstance(raw_cables, list):
            raise GroundTruthError(f"{source}: 'cables' must be a list, got {_kind(raw_cables)}")
        cables = tuple(_parse_cable(c, f"cables[{i}]", source) for i, c in enumerate(raw_cables))
        seen: set[int] = set()
        for cable in cables:
            if cable.id in seen:
                raise GroundTruthError(f"{source}: 'cables' holds the id {cable.id} twice")
            seen.add(cable.id)

        raw_hubs = _require(d, "hubs", source)
        if not isinstance(raw_hubs, list):
            raise GroundTruthError(f"{source}: 'hubs' must be a list, got {_kind(raw_hubs)}")
        hubs = tuple(_parse_box(h, f"hubs[{i}]", source) for i, h in enumerate(raw_hubs))

        crossings = _count(_require(d, "crossings", source), "crossings", source)
        tangential = _count(
            _require(d, "tangential_crossings", source), "tangential_crossings", source
        )
        tier = _optional_int(d.get("tier"), "tier", source)
        seed = _optional_int(d.get("seed"), "seed", source)
        return cls(
            width=width,
            height=height,
            px_per_cm=px_per_cm,
            cable_width_px=cable_width_px,
            cables=cables,
            hubs=hubs,
            crossings=crossings,
            tangential_crossings=tangential,
            tier=tier,
            seed=seed,
        )


def load_ground_truth(path: str | Path) -> SceneGroundTruth:
    """Read and validate a §2 ``scene.json``.

    Raises:
        GroundTruthError: the file is missing, unreadable, not JSON, or breaks the contract.
    """
    source = str(path)
    d = _read_json(path)
    if isinstance(d, dict) and "px_per_cm" not in d and "divergence_points" in d:
        raise GroundTruthError(
            f"{source}: this is a traces.json, not a scene's ground truth (scene.json): "
            "give the ground truth first, then the traces"
        )
    return SceneGroundTruth.from_dict(d, source=source)


def load_predicted_paths(path: str | Path) -> list[np.ndarray]:
    """Read a §1 ``traces.json`` and return its ``cables[].path`` as (N, 2) float arrays.

    Only ``cables`` and each entry's ``path`` are checked; other fields are ignored. A path may
    hold fewer than 2 points (the metric counts it but gives it no credit).

    Raises:
        GroundTruthError: the file is missing, unreadable, not JSON, or ``cables[].path`` is not
            a list of finite [x, y] pairs.
    """
    source = str(path)
    d = _read_json(path)
    if not isinstance(d, dict):
        raise GroundTruthError(f"{source}: the top level must be a JSON object, got {_kind(d)}")
    raw_cables = _require(d, "cables", source)
    if not isinstance(raw_cables, list):
        raise GroundTruthError(f"{source}: 'cables' must be a list, got {_kind(raw_cables)}")
    paths: list[np.ndarray] = []
    for i, cable in enumerate(raw_cables):
        field = f"cables[{i}]"
        if not isinstance(cable, dict):
            raise GroundTruthError(f"{source}: '{field}' must be an object, got {_kind(cable)}")
        raw_path = _require(cable, "path", source, prefix=f"{field}.")
        paths.append(_points(raw_path, f"{field}.path", source, min_points=0))
    return paths


# --------------------------------------------------------------------------------------------
# helpers


def _read_json(path: str | Path) -> Any:
    """Decode a JSON file, turning every I/O or syntax failure into a GroundTruthError."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GroundTruthError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise GroundTruthError(f"{p}: is a directory, expected a JSON file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GroundTruthError(f"{p}: cannot be read as UTF-8 text ({exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise GroundTruthError(
            f"{p}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from None


def _kind(value: Any) -> str:
    """A short name of a JSON value's type, for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def _require(d: dict, key: str, source: str, prefix: str = "") -> Any:
    """``d[key]``, or a GroundTruthError naming the missing field."""
    if key not in d:
        raise GroundTruthError(f"{source}: missing required field '{prefix}{key}'")
    return d[key]


def _is_number(value: Any) -> bool:
    """True for a JSON number (bools excluded)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _finite_float(value: Any, field: str, source: str) -> float:
    if not _is_number(value) or not math.isfinite(value):
        raise GroundTruthError(f"{source}: '{field}' must be a finite number, got {_kind(value)}")
    return float(value)


def _positive_float(value: Any, field: str, source: str) -> float:
    number = _finite_float(value, field, source)
    if number <= 0:
        raise GroundTruthError(f"{source}: '{field}' must be > 0, got {number!r}")
    return number


def _integer(value: Any, field: str, source: str) -> int:
    """An int, also accepting a float with an integral value (e.g. 9.0)."""
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        return int(value)
    raise GroundTruthError(f"{source}: '{field}' must be an integer, got {_kind(value)}")


def _positive_int(value: Any, field: str, source: str) -> int:
    number = _integer(value, field, source)
    if number <= 0:
        raise GroundTruthError(f"{source}: '{field}' must be > 0, got {number}")
    return number


def _count(value: Any, field: str, source: str) -> int:
    number = _integer(value, field, source)
    if number < 0:
        raise GroundTruthError(f"{source}: '{field}' must be >= 0, got {number}")
    return number


def _optional_int(value: Any, field: str, source: str) -> int | None:
    return None if value is None else _integer(value, field, source)


def _points(value: Any, field: str, source: str, min_points: int) -> np.ndarray:
    """A list of [x, y] number pairs as a finite (N, 2) float array with N >= min_points."""
    if not isinstance(value, list):
        raise GroundTruthError(
            f"{source}: '{field}' must be a list of [x, y] points, got {_kind(value)}"
        )
    for j, point in enumerate(value):
        if (
            not isinstance(point, list)
            or len(point) != 2
            or not all(_is_number(c) and math.isfinite(c) for c in point)
        ):
            raise GroundTruthError(
                f"{source}: '{field}[{j}]' must be an [x, y] pair of finite numbers, "
                f"got {_kind(point)}"
            )
    if len(value) < min_points:
        raise GroundTruthError(
            f"{source}: '{field}' must hold at least {min_points} points, got {len(value)}"
        )
    return np.asarray(value, dtype=float).reshape(len(value), 2)


def _point(value: Any, field: str, source: str) -> Point:
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(_is_number(c) and math.isfinite(c) for c in value)
    ):
        raise GroundTruthError(
            f"{source}: '{field}' must be an [x, y] pair of finite numbers, got {_kind(value)}"
        )
    return (float(value[0]), float(value[1]))


def _parse_box(value: Any, field: str, source: str) -> tuple[float, float, float, float]:
    if (
        not isinstance(value, list)
        or len(value) != 4
        or not all(_is_number(c) and math.isfinite(c) for c in value)
    ):
        raise GroundTruthError(
            f"{source}: '{field}' must be a box [x0, y0, x1, y1] of finite numbers, "
            f"got {_kind(value)}"
        )
    x0, y0, x1, y1 = (float(c) for c in value)
    return (x0, y0, x1, y1)


def _parse_cable(value: Any, field: str, source: str) -> TrueCable:
    if not isinstance(value, dict):
        raise GroundTruthError(f"{source}: '{field}' must be an object, got {_kind(value)}")
    cable_id = _integer(_require(value, "id", source, f"{field}."), f"{field}.id", source)
    path = _points(
        _require(value, "path", source, f"{field}."), f"{field}.path", source, min_points=2
    )
    path.setflags(write=False)  # the value is frozen: so is its array
    arc = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    if arc <= 0:
        raise GroundTruthError(f"{source}: '{field}.path' has zero length (all points equal)")
    raw_connectors = _require(value, "connectors", source, f"{field}.")
    if not isinstance(raw_connectors, list) or len(raw_connectors) != 2:
        raise GroundTruthError(
            f"{source}: '{field}.connectors' must be a list of two [x, y] points, "
            f"got {_kind(raw_connectors)}"
        )
    connectors = (
        _point(raw_connectors[0], f"{field}.connectors[0]", source),
        _point(raw_connectors[1], f"{field}.connectors[1]", source),
    )
    length_px = _finite_float(
        _require(value, "length_px", source, f"{field}."), f"{field}.length_px", source
    )
    if length_px < 0:
        raise GroundTruthError(f"{source}: '{field}.length_px' must be >= 0, got {length_px!r}")
    if abs(length_px - arc) > _LENGTH_MISMATCH_WARN * arc:
        logger.warning(
            "%s: '%s.length_px' is %.1f but its path is %.1f px long; the metric uses the path",
            source,
            field,
            length_px,
            arc,
        )
    return TrueCable(id=cable_id, path=path, connectors=connectors, length_px=length_px)
