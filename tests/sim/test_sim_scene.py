"""Random simulated scenes: deterministic for a seed, tier-faithful, seen by our perception."""

from __future__ import annotations

import numpy as np
import pytest

from app.config import load_perception_config
from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import score_scene
from app.perception.pipeline import perceive
from app.sim.camera import CameraConfig
from app.sim.cell_config import CellConfig
from app.sim.pybullet_quiet import p
from app.sim.sim_scene import draw_layout, layout_spec, make_sim_scene
from app.sim.world import WorldError, smooth_centreline

from .conftest import Scene


def test_same_seed_gives_the_same_image(tier1: Scene, cell: CellConfig, camera_cfg) -> None:
    image, gt, world = make_sim_scene(1, 0, "none", cell, camera_cfg)
    world.close()
    assert np.array_equal(image, tier1.image)
    assert gt["cables"][0]["path"] == tier1.gt["cables"][0]["path"]


def test_a_different_seed_gives_a_different_layout(cell: CellConfig) -> None:
    spec = layout_spec(1, cell)
    a = draw_layout(spec, cell, np.random.default_rng(0))
    b = draw_layout(spec, cell, np.random.default_rng(1))
    assert len(a.centrelines_xy) == len(b.centrelines_xy) == 2
    assert not np.allclose(a.centrelines_xy[0][:50], b.centrelines_xy[0][:50])


def test_layouts_fit_the_workspace_with_the_tiers_cables_and_hubs(cell: CellConfig) -> None:
    ws = cell.workspace
    for tier, n_cables, hubs in ((4, None, 2), (4, 6, 4)):
        lay = draw_layout(layout_spec(tier, cell, n_cables), cell, np.random.default_rng(3))
        assert len(lay.centrelines_xy) == (n_cables or 4) and len(lay.hubs) == hubs
        pts = np.vstack(lay.centrelines_xy)
        assert ws.x_min_m <= pts[:, 0].min() and pts[:, 0].max() <= ws.x_max_m
        assert ws.y_min_m <= pts[:, 1].min() and pts[:, 1].max() <= ws.y_max_m


def test_unknown_clutter_is_refused(cell: CellConfig, camera_cfg: CameraConfig) -> None:
    with pytest.raises(WorldError, match="clutter"):
        make_sim_scene(1, 0, "fog", cell, camera_cfg)


def test_perception_finds_the_hubs_and_connectors_of_a_render(tier1: Scene) -> None:
    result = perceive(tier1.image, load_perception_config())
    assert len(result.hubs) == 2
    assert len(result.connectors) == 4
    score = score_scene(SceneGroundTruth.from_dict(tier1.gt), [c.path for c in result.cables])
    assert 0.0 <= score.percent_correct <= 100.0


def test_background_clutter_lays_distractors_clear_of_the_cables(
    cell: CellConfig, camera_cfg: CameraConfig
) -> None:
    bg = cell.background
    seen = set()
    for seed in (1, 2):
        image, gt, world = make_sim_scene(1, seed, "background", cell, camera_cfg)
        try:
            specs = [d.spec for d in world.distractors]
            assert bg.distractor_count_min <= len(specs) <= bg.distractor_count_max
            assert gt["objects"] == []  # table clutter, not objects lying on cables
            lines = np.vstack([smooth_centreline(q, 0.001) for q in world.all_cable_points()])
            for spec in specs:
                seen.add((spec.kind, spec.colour_rgb))
                reach = 0.5 * np.hypot(*spec.size_xy_m)
                gap = np.hypot(*(lines[:, :2] - [spec.x_m, spec.y_m]).T).min() - reach
                assert gap >= bg.distractor_clearance_m - 1e-9
                body = next(d.body for d in world.distractors if d.spec is spec)
                pos, _ = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
                assert pos[2] == pytest.approx(cell.table.surface_z_m + spec.height_m / 2)
        finally:
            world.close()
        again, _, world = make_sim_scene(1, seed, "background", cell, camera_cfg)
        world.close()
        assert np.array_equal(image, again)  # the same seed, the same distractors
    assert len(seen) >= 2  # more than one kind of distractor
