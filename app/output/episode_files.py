"""An episode's run folder: every step's image, overlay and traces, the final metrics, the tree
and the report.

Layout of ``run_dir``::

    step_00/image.png  overlay.png  traces.json     one folder per step (the overlay with
                                                    the edge of the arms' reach, when the
                                                    writer is given the projection)
    ...
    episode.json        the episode step by step (what app/output/episode_report.py reads)
    metrics.json        the final figures (initial and final percent, primitives and how many
                        of them moved both arms at once, time, end)
    tree.dot tree.txt   the tree (tree.svg / tree.png too when graphviz is installed)
    report.html         one self-contained page to read the episode
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import py_trees

from app.output.episode_report import write_report
from app.output.overlay import draw_overlay
from app.output.reach_outline import draw_reach_outline, reach_mask
from app.output.traces_json import write_traces
from app.output.tree_render import write_tree_files
from app.perception.cable_distance import NoPlan
from app.perception.dilation_plan import DilationPlan
from app.robot.robot_config import WorkspaceConfig
from app.tree.episode import EpisodeResult, StepRecord
from app.tree.episode_state import StepAction
from skills.projection import TableProjection

log = logging.getLogger(__name__)


def _r(value: float | None, nd: int = 2) -> float | None:
    return None if value is None else round(float(value), nd)


def _plan_kind(plan: object) -> str:
    if isinstance(plan, NoPlan):
        return "none"
    return "dilation" if isinstance(plan, DilationPlan) else "push"


def _action_document(action: StepAction | None) -> dict[str, Any] | None:
    if action is None:
        return None
    tried = [
        {
            "primitive": r.primitive.value,
            "target_xy": [_r(v, 1) for v in r.target_xy],
            "why_not": r.why_not,
        }
        for r in action.refusals
    ]
    if action.primitive is None:
        return {
            "primitive": "none",
            "target_xy": None,
            "arm": None,
            "why": "",
            "outcome": "none",
            "message": "nothing could be run",
            "tried": tried,
            "motion_s": 0.0,
        }
    outcome = action.outcome
    return {
        "primitive": action.primitive.value,
        "target_xy": [_r(v, 1) for v in action.target_xy] if action.target_xy else None,
        "arm": action.arm,
        "why": action.why,
        "outcome": outcome.status.value if outcome else "none",
        "message": outcome.message if outcome else "",
        "tried": tried,
        "motion_s": _r(action.motion_s),
    }


class EpisodeWriter:
    """Writes the run folder as the episode goes (``write_step``) and at its end (``finish``).
    Given the camera's ``projection`` and the robot's ``workspace``, each overlay also shows
    the edge of the part of the picture the arms reach (:mod:`app.output.reach_outline`)."""

    def __init__(
        self,
        run_dir: Path,
        *,
        projection: TableProjection | None = None,
        workspace: WorkspaceConfig | None = None,
    ) -> None:
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.steps: list[dict[str, Any]] = []
        self._projection = projection
        self._workspace = workspace
        self._reach: np.ndarray | None = None

    def _reach_for(self, height: int, width: int) -> np.ndarray | None:
        """The reach mask for images of this size (the camera does not move: made once)."""
        if self._projection is None or self._workspace is None:
            return None
        if self._reach is None or self._reach.shape != (height, width):
            self._reach = reach_mask(self._projection, self._workspace, width, height)
        return self._reach

    def write_step(self, record: StepRecord) -> None:
        folder = f"step_{record.index:02d}"
        out = self.run_dir / folder
        out.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(out / "image.png"), cv2.cvtColor(record.image, cv2.COLOR_RGB2BGR))
        overlay = draw_overlay(record.image, record.result)
        reach = self._reach_for(*record.image.shape[:2])
        if reach is not None:
            overlay = draw_reach_outline(overlay, reach)
        cv2.imwrite(str(out / "overlay.png"), cv2.cvtColor(overlay, cv2.COLOR_RGB2BGR))
        write_traces(record.result, "image.png", out / "traces.json")
        result = record.result
        self.steps.append(
            {
                "index": record.index,
                "image": f"{folder}/image.png",
                "overlay": f"{folder}/overlay.png",
                "traces": f"{folder}/traces.json",
                "percent_correct": _r(record.percent),
                "resolved_pairs": sum(c.resolved for c in result.cables),
                "cables_estimated": result.estimated_cables,
                "untraced_share": _r(result.untraced.share, 4),
                "divergence_points": [
                    {
                        "xy": [_r(v, 1) for v in d.xy],
                        "kind": d.kind.value,
                        "traces": list(d.traces),
                        "at_contact": d.at_contact,
                        "plan": _plan_kind(p),
                    }
                    for d, p in zip(result.divergence_points, result.plans, strict=True)
                ],
                "objects": [{"id": o.id, "occludes": list(o.occludes)} for o in result.objects],
                "action": _action_document(record.action),
                "tree": record.tree_text,
                "perception_s": _r(result.timing_s["total"], 3),
                "motion_sim_s": _r(record.action.motion_s if record.action else 0.0),
                "wall_s": _r(record.wall_s),
            }
        )

    def finish(
        self,
        episode: EpisodeResult,
        scene: dict[str, Any],
        title: str,
        root: py_trees.behaviour.Behaviour,
    ) -> dict[str, Any]:
        """Writes episode.json, metrics.json, the tree files and report.html; returns the
        metrics."""
        metrics = {
            "initial_percent": _r(episode.initial_percent),
            "final_percent": _r(episode.final_percent),
            "primitives": episode.primitives(),
            "both_arms_steps": episode.both_arms_steps(),
            "all_correct": episode.all_correct,
            "steps": len(episode.steps),
            "wall_s": _r(episode.wall_s, 1),
            "sim_s": _r(episode.sim_s, 1),
            "ended": episode.end.reason.value,
            "end_message": episode.end.message,
        }
        written = write_tree_files(root, self.run_dir, "tree")
        tree_files = {p.suffix.lstrip("."): p.name for p in written}
        document = {
            "title": title,
            "scene": scene,
            "steps": self.steps,
            "final": metrics,
            "tree_files": tree_files,
        }
        (self.run_dir / "episode.json").write_text(json.dumps(document, indent=1))
        (self.run_dir / "metrics.json").write_text(json.dumps(metrics, indent=1))
        write_report(self.run_dir, document)
        return metrics
