"""``traces.json``: the perception result in the format of CONTRACTS.md §1.

Beyond the contract's fields (which are all present, with the contract's names and meanings),
each cable carries ``stop`` (why its trace ended), each connector ``paired`` (false for a
connector whose cable could not be paired, e.g. the odd one out), each divergence point its
``plan`` (below), each object its ``centre``, ``short_axis`` (unit vector along its short side),
side lengths ``short_side_px`` / ``long_side_px`` and ``hides_cable`` (a cable enters it,
whether or not a trace reached it), and the top level ``cable_width_px``, ``polarity``,
``segmented`` (what the segmenters saw, app/perception/cable_contrast.py: ``"as is"``, or for a
coloured picture ``"brightness"`` or ``"brightness and colour"``), ``untraced`` (below) and
``warnings``; with redraws on (app/perception/redraws.py),
``redraws``: ``kept`` (which draw the result is, 0 the image itself) and every draw's
``untraced_shares``; ``second_tries`` (app/perception/second_tries.py): every kept second try,
its ``trace`` (the index in connector order, which is its start connector's), the ``point``
it was traced again from, its ``heading_rad``, and the answer's ``agreeing_pairs`` (resolved
pairs whose two traces agree) and
``untraced_share`` before and after it. Readers of the contract can ignore them.

``untraced`` is the cable in the picture that no trace covers (app/perception/untraced.py):
``share`` of the cable's length (0 when the traces explain all of it), ``length_px``, and each
stretch's ``points`` (the skeleton pixels of the cable mask there, not in path order).

A divergence point's ``plan``, in image pixels like everything else:

- ``{"kind": "push", "start", "through", "end", "direction", "path", ...}``: the Divergence
  Push. The gripper goes down at ``start`` (on a ridge of the Cable Distance Transform, at least
  ``gripper_clearance_px`` from every cable), slides along ``path`` through the divergence
  point ``through`` and on to ``end``; ``direction`` is the unit push direction at ``through``;
  ``contact`` is the inclusive index range of ``path`` where it touches the cables it pushes
  (null when it touches none).
- ``{"kind": "dilation", "point", "clearance_px", "region_area_px2", ...}``: the Cluster
  Dilation. The closed gripper goes down at ``point`` (p*), which is ``clearance_px`` from the
  nearest cable, and opens there.
- ``{"kind": "none", "reason"}``: no safe motion was found; ``reason`` says why.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from app import __version__
from app.perception.motion_plans import DilationPlan, MotionPlan, PushPlan
from app.perception.pipeline import PerceptionResult


def _r(v: float, nd: int = 2) -> float:
    return round(float(v), nd)


def _path(path: np.ndarray) -> list[list[float]]:
    return [[_r(x), _r(y)] for x, y in np.asarray(path, dtype=np.float64)]


def _xy(p) -> list[float]:
    return [_r(p[0]), _r(p[1])]


# A push path is written with points about this far apart (it is planned about 1 px apart).
PUSH_PATH_STEP_PX = 3.0


def _push_path(plan: PushPlan) -> tuple[np.ndarray, list[int] | None]:
    """The push path thinned to about ``PUSH_PATH_STEP_PX`` between points, keeping its ends,
    the divergence point and the contact stretch's ends; the contact range re-indexed."""
    path = np.asarray(plan.path, np.float64)
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    every = max(1, int(PUSH_PATH_STEP_PX / max(float(np.median(steps)) if len(steps) else 1, 1e-6)))
    keep = {0, len(path) - 1, plan.through_index, *range(0, len(path), every)}
    if plan.contact is not None:
        keep.update(plan.contact)
    kept = np.array(sorted(keep))
    contact = None
    if plan.contact is not None:
        contact = [
            int(np.searchsorted(kept, plan.contact[0])),
            int(np.searchsorted(kept, plan.contact[1])),
        ]
    return path[kept], contact


def plan_document(plan: MotionPlan) -> dict[str, Any]:
    """One motion plan as plain JSON values (see the module docstring)."""
    if isinstance(plan, PushPlan):
        path, contact = _push_path(plan)
        return {
            "kind": "push",
            "start": _xy(plan.start_xy),
            "through": _xy(plan.through_xy),
            "end": _xy(plan.end_xy),
            "direction": [_r(plan.direction[0], 4), _r(plan.direction[1], 4)],
            "path": _path(path),
            "contact": contact,
            "start_clearance_px": _r(plan.start_clearance_px),
            "min_clearance_px": _r(plan.min_clearance_px),
            "gripper_clearance_px": _r(plan.gripper_clearance_px),
            "follows_ridge": plan.follows_ridge,
        }
    if isinstance(plan, DilationPlan):
        return {
            "kind": "dilation",
            "point": _xy(plan.point_xy),
            "clearance_px": _r(plan.clearance_px),
            "region_area_px2": _r(plan.region_area_px2, 1),
            "open_threshold_px": _r(plan.open_threshold_px),
        }
    return {"kind": "none", "reason": plan.reason}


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
                "at_contact": d.at_contact,
                "plan": plan_document(plan),
            }
            for d, plan in zip(result.divergence_points, result.plans, strict=True)
        ],
        "objects": [
            {
                "id": o.id,
                "polygon": _path(o.polygon),
                "occludes": list(o.occludes),
                "hides_cable": o.hides_cable,
                "centre": _xy(o.centre_xy),
                "short_axis": [_r(o.short_axis[0], 4), _r(o.short_axis[1], 4)],
                "short_side_px": _r(o.short_side_px),
                "long_side_px": _r(o.long_side_px),
            }
            for o in result.objects
        ],
        "timing_s": {
            "total": _r(result.timing_s["total"], 4),
            "per_cable": _r(result.timing_s["per_cable"], 4),
        },
        "version": __version__,
        "cable_width_px": _r(result.cable_width_px),
        "polarity": result.polarity.value,
        "segmented": result.segmentation.picture,
        "untraced": {
            "share": _r(result.untraced.share, 4),
            "length_px": _r(result.untraced.length_px, 1),
            "stretches": [
                {"points": [[_r(x, 1), _r(y, 1)] for x, y in stretch]}
                for stretch in result.untraced.stretches
            ],
        },
        "warnings": list(result.warnings),
        "second_tries": [
            {
                "trace": t.trace,
                "point": _xy(t.xy),
                "heading_rad": _r(t.heading_rad, 4),
                "agreeing_pairs": [t.before.agreeing, t.after.agreeing],
                "untraced_share": [_r(t.before.untraced_share, 4), _r(t.after.untraced_share, 4)],
            }
            for t in result.second_tries
        ],
    } | _redraws(result)


def _redraws(result: PerceptionResult) -> dict:
    if not result.draw_untraced_shares:
        return {}
    shares = [_r(v, 4) for v in result.draw_untraced_shares]
    doc = {"kept": result.draw, "untraced_shares": shares}
    if result.draw_disagreements:
        doc["backward_disagreements"] = list(result.draw_disagreements)
    return {"redraws": doc}


def write_traces(result: PerceptionResult, image_name: str, path: str | Path) -> None:
    """Write ``traces.json`` for ``result``."""
    Path(path).write_text(json.dumps(traces_document(result, image_name)) + "\n", "utf-8")
