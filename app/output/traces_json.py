"""``traces.json``: the perception result in the format of CONTRACTS.md §1.

Beyond the contract's fields (which are all present, with the contract's names and meanings),
each cable carries ``stop`` (why its trace ended), each connector ``paired`` (false for a
connector whose cable could not be paired, e.g. the odd one out), and the top level
``cable_width_px``, ``polarity`` and ``warnings``. Readers of the contract can ignore them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from app import __version__
from app.perception.pipeline import PerceptionResult


def _r(v: float, nd: int = 2) -> float:
    return round(float(v), nd)


def _path(path: np.ndarray) -> list[list[float]]:
    return [[_r(x), _r(y)] for x, y in np.asarray(path, dtype=np.float64)]


def traces_document(result: PerceptionResult, image_name: str) -> dict[str, Any]:
    """The §1 document for ``result`` as plain JSON-serialisable values."""
    paired = result.paired_connectors
    return {
        "image": image_name,
        "width": result.width,
        "height": result.height,
        "connectors": [
            {
                "id": c.id,
                "xy": [_r(c.xy[0]), _r(c.xy[1])],
                "hub": c.hub,
                "score": _r(c.score, 3),
                "paired": c.id in paired,
            }
            for c in result.connectors
        ],
        "hubs": [{"id": h.id, "box": list(h.box)} for h in result.hubs],
        "cables": [
            {
                "id": cab.id,
                "connectors": [cab.connectors[0], cab.connectors[1]],
                "resolved": cab.resolved,
                "path": _path(cab.path),
                "stop": cab.stop.value,
            }
            for cab in result.cables
        ],
        "divergence_points": [
            {
                "xy": [_r(d.xy[0]), _r(d.xy[1])],
                "kind": d.kind.value,
                "density": d.density,
                "traces": list(d.traces),
            }
            for d in result.divergence_points
        ],
        "objects": [],
        "timing_s": {
            "total": _r(result.timing_s["total"], 4),
            "per_cable": _r(result.timing_s["per_cable"], 4),
        },
        "version": __version__,
        "cable_width_px": _r(result.cable_width_px),
        "polarity": result.polarity.value,
        "warnings": list(result.warnings),
    }


def write_traces(result: PerceptionResult, image_name: str, path: str | Path) -> None:
    """Write ``traces.json`` for ``result``."""
    Path(path).write_text(json.dumps(traces_document(result, image_name)) + "\n", "utf-8")
