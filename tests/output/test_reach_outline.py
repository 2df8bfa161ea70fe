"""The edge of the arms' reach on an episode's overlays."""

from __future__ import annotations

import numpy as np
import pytest

from app.output.reach_outline import REACH_COLOUR, draw_reach_outline, reach_mask
from app.robot.robot_config import WorkspaceConfig


class _TopDown:
    """A camera straight above the table: pixel (0, 0) at world (0.8, 0.5), image x to -y
    and image y to -x, 1 mm a pixel."""

    def pixel_to_table(self, xy):
        return 0.8 - 0.001 * float(xy[1]), 0.5 - 0.001 * float(xy[0])


#: A footprint with one far corner cut; on the left it runs on past the 1000 x 700 px picture.
FOOTPRINT = WorkspaceConfig(
    footprint_xy_m=((0.2, -0.4), (0.6, -0.4), (0.7, -0.2), (0.7, 0.6), (0.2, 0.6)),
    z_min_m=0.2,
    z_max_m=0.45,
)


def test_the_mask_holds_the_pixels_that_see_the_footprint() -> None:
    mask = reach_mask(_TopDown(), FOOTPRINT, 1000, 700)
    assert mask.shape == (700, 1000)
    rng = np.random.default_rng(0)
    pts = rng.uniform([0, 0], [999, 699], size=(2000, 2))
    table = np.array([_TopDown().pixel_to_table(p) for p in pts])
    depth = FOOTPRINT.inside_depth_m(table)
    clear = np.abs(depth) > 0.002  # 2 px from the edge
    got = mask[pts[:, 1].astype(int), pts[:, 0].astype(int)]
    assert np.array_equal(got[clear], depth[clear] >= 0)
    # the cut corner: far (x 0.65) on the right (y -0.35) is outside, on the left inside
    assert not mask[150, 850] and mask[150, 150]
    with pytest.raises(ValueError, match="cells"):
        reach_mask(_TopDown(), FOOTPRINT, 0, 700)


def test_the_outline_runs_along_the_edge_inside_the_picture_only() -> None:
    mask = reach_mask(_TopDown(), FOOTPRINT, 1000, 700)
    picture = np.full((700, 1000, 3), 40, np.uint8)
    out = draw_reach_outline(picture, mask)
    assert np.array_equal(picture, np.full((700, 1000, 3), 40, np.uint8))  # not modified
    changed = np.any(out != picture, axis=2)
    ys, xs = np.nonzero(changed)
    table = np.array([_TopDown().pixel_to_table((x, y)) for x, y in zip(xs, ys, strict=True)])
    assert len(xs) > 1000 and np.abs(FOOTPRINT.inside_depth_m(table)).max() < 0.006
    # the near edge (x 0.2 m: row 600) and the cut corner's edge are drawn in the outline's
    # colour; where the footprint runs past the picture's own border nothing is drawn
    assert tuple(out[600, 500]) == REACH_COLOUR
    assert changed[150, 850 - 50 : 850 + 50].any()
    assert not changed[:3, :].any() and not changed[:, :3].any()
