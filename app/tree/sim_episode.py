"""One closed-loop episode in the simulated cell: a seeded scene, the YuMi, the tree, the score.

:func:`run_sim_episode` lays out the tier's scene (cables, hubs, and objects or a textured
table for the clutter), loads the robot with both arms at home, builds the gated pybullet
backend and the tree, and runs the episode. The simulator's state is read only by the scorer
(the truth at the moment of each image, CONTRACTS.md §3); the tree sees only the images.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from app.backends.camera_projection import CameraTableProjection
from app.backends.factory import make_backend
from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import SceneScore, score_scene
from app.perception.draw_pool import DrawPool
from app.perception.pipeline import PerceptionResult
from app.robot.kinematics import YumiKinematics
from app.sim.camera import Camera, load_camera_config
from app.sim.cell_config import load_cell_config
from app.sim.ground_truth import scene_ground_truth
from app.sim.sim_scene import make_sim_scene
from app.tree.episode import EpisodeResult, StepRecord
from app.tree.recorded_episode import run_recorded_episode
from app.tree.tree_config import TraceConfig

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimEpisodeSpec:
    """Which scene: its tier, seed and clutter (``none``, ``foreground``, ``background``),
    and optionally a cable count other than the tier's (the stress tiers)."""

    tier: int
    seed: int
    clutter: str
    n_cables: int | None = None

    @property
    def title(self) -> str:
        cables = f", {self.n_cables} cables" if self.n_cables else ""
        return f"TRACE episode: tier {self.tier}{cables}, seed {self.seed}, {self.clutter} clutter"


@dataclass
class SimEpisode:
    """An episode's result, the scene's statistics at the start and its ground truth then
    (CONTRACTS.md §2; its cables' ends, held in the hubs, stay where they are)."""

    result: EpisodeResult
    scene: dict
    metrics: dict | None
    truth: dict


def run_sim_episode(
    spec: SimEpisodeSpec,
    config: TraceConfig,
    run_dir: Path | None = None,
    gui: bool = False,
    display: Callable[[str], None] | None = None,
    on_step: Callable[[StepRecord], None] | None = None,
) -> SimEpisode:
    """Run one episode (see the module docstring); with ``run_dir``, write its run folder
    (app/output/episode_files.py). ``display`` gets the tree's text whenever it changes."""
    # the redraws' workers start their imports while the scene is laid out
    draws = DrawPool.for_redraws(config.step_perception.redraws)
    try:
        cell = load_cell_config()
        camera_cfg = load_camera_config()
        camera = Camera(camera_cfg)
        _, gt0, world = make_sim_scene(
            spec.tier, spec.seed, spec.clutter, cell, camera_cfg, spec.n_cables, gui, robot=True
        )
        scene = {
            "tier": spec.tier,
            "seed": spec.seed,
            "clutter": spec.clutter,
            "cables": len(gt0["cables"]),
            "crossings": gt0["crossings"],
            "tangential_crossings": gt0["tangential_crossings"],
            "objects": len(gt0["objects"]),
        }
        kin = YumiKinematics(config.robot)
        backend = make_backend(
            "pybullet",
            kin=kin,
            cfg=config.robot,
            world=world,
            camera=camera,
            textured=spec.clutter == "background",
            render_seed=spec.seed,
        )

        def scorer(result: PerceptionResult) -> SceneScore:
            truth = scene_ground_truth(world, camera, tier=spec.tier, seed=spec.seed)
            gt = SceneGroundTruth.from_dict(truth, "the simulated scene")
            return score_scene(gt, [c.path for c in result.cables])

        result, metrics = run_recorded_episode(
            config,
            backend,
            kin,
            CameraTableProjection(camera, cell.table.surface_z_m),
            run_dir=run_dir,
            scene=scene,
            title=spec.title,
            scorer=scorer,
            on_step=on_step,
            display=display,
            draws=draws,
        )
    finally:
        draws.close()
    return SimEpisode(result, scene, metrics, gt0)
