"""How many crossings the simulated cell's scenes have, per tier (a measurement, not a test).

For each tier and seed, the scene is laid in the pybullet cell and settled as for ``run.py
scene`` (:func:`app.sim.sim_scene.settled_scene_world`), and its crossings and tangential
crossings are counted on the true centrelines the camera sees (the ground truth's own count,
CONTRACTS.md §2); the image is not rendered. The rows compare the mean over the seeds with
the generator's targets (METHOD.md's table: crossings 12/15/30/40, tangential 2/3/3-4/4-5;
the stress tiers scaled from tier 4 by their cable count).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from app.sim.camera import Camera, load_camera_config
from app.sim.cell_config import load_cell_config
from app.sim.ground_truth import scene_ground_truth
from app.sim.sim_scene import layout_spec, settled_scene_world

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TierStatistics:
    """One tier's scenes: the counts per seed and the generator's targets."""

    tier_key: str
    n_cables: int
    crossings: tuple[int, ...]
    tangential: tuple[int, ...]
    crossings_target: int
    tangential_target: int

    @property
    def n_scenes(self) -> int:
        return len(self.crossings)


def scene_statistics(
    tiers: Sequence[tuple[str, int, int | None]],
    seeds: Sequence[int],
    progress: Callable[[int, int], None] | None = None,
) -> list[TierStatistics]:
    """Settle every (tier, seed) scene without objects and count its crossings.

    ``tiers``: (name, tier, cable count or None for the tier's own), e.g. ``("stress6", 4,
    6)``. ``progress(done, total)`` is called after each scene.
    """
    cell = load_cell_config()
    camera = Camera(load_camera_config())
    total, done = len(tiers) * len(seeds), 0
    out = []
    for key, tier, n_cables in tiers:
        spec = layout_spec(tier, cell, n_cables)
        crossings, tangential = [], []
        for seed in seeds:
            world, _ = settled_scene_world(tier, seed, "none", cell, n_cables)
            try:
                gt = scene_ground_truth(world, camera, tier=tier, seed=seed)
            finally:
                world.close()
            crossings.append(int(gt["crossings"]))
            tangential.append(int(gt["tangential_crossings"]))
            log.debug("tier %s seed %d: %s", key, seed, crossings[-1])
            done += 1
            if progress is not None:
                progress(done, total)
        out.append(
            TierStatistics(
                tier_key=key,
                n_cables=spec.n_cables,
                crossings=tuple(crossings),
                tangential=tuple(tangential),
                crossings_target=spec.crossings_target,
                tangential_target=spec.tangential_target,
            )
        )
    return out


def statistics_markdown(rows: Sequence[TierStatistics]) -> str:
    """The table ``bench-scenes`` prints: per tier, mean and standard deviation (and range)
    of the crossings and tangential crossings against the targets."""

    def cell(values: tuple[int, ...]) -> str:
        v = np.asarray(values, dtype=float)
        return f"{v.mean():.1f} ± {v.std():.1f} ({int(v.min())}-{int(v.max())})"

    lines = [
        "| tier | cables | scenes | crossings | target | tangential | target |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.tier_key} | {r.n_cables} | {r.n_scenes} | {cell(r.crossings)} | "
            f"{r.crossings_target} | {cell(r.tangential)} | {r.tangential_target} |"
        )
    return "\n".join(lines)
