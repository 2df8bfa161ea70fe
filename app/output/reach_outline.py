"""Where the arms can act, drawn on an episode's overlays: the edge of the workspace footprint
as the camera sees it.

:func:`reach_mask` maps a grid of image pixels onto the table through the camera's
projection (any ``pixel_to_table``, as the skills use) and keeps those whose table point lies
inside the footprint; :func:`draw_reach_outline` draws that region's edge inside the image
(its run along the image's own border is left out), so that a person reading the run folder
sees which divergence points and objects lie beyond the arms' reach.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.robot.robot_config import WorkspaceConfig
from skills.projection import TableProjection

#: The outline's colour (RGB): a pale green, apart from the traces' and the plans' colours.
REACH_COLOUR = (150, 210, 150)


def reach_mask(
    projection: TableProjection,
    workspace: WorkspaceConfig,
    width: int,
    height: int,
    cell_px: int = 16,
) -> np.ndarray:
    """A boolean (height, width) image: True where the pixel sees a table point inside the
    workspace footprint. The depth inside the footprint (negative outside) is found at the
    pixels every ``cell_px`` and interpolated between them: the footprint's edges are
    straight on the table, so their image is smooth at any cell size a camera's lens allows."""
    if width < 1 or height < 1 or cell_px < 1:
        raise ValueError(f"an image of {width} x {height} px in cells of {cell_px} px")
    xs = np.arange(0, width + cell_px, cell_px, dtype=float)
    ys = np.arange(0, height + cell_px, cell_px, dtype=float)
    table = np.array([projection.pixel_to_table((x, y)) for y in ys for x in xs])
    depth = workspace.inside_depth_m(table).reshape(len(ys), len(xs)).astype(np.float32)
    # pixel (x, y) of the full image lies at x / cell_px of the coarse grid
    fx = np.arange(width, dtype=np.float32) / cell_px
    fy = np.arange(height, dtype=np.float32) / cell_px
    map_x, map_y = np.meshgrid(fx, fy)
    fine = cv2.remap(depth, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return fine >= 0.0


def draw_reach_outline(rgb: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``rgb`` with the edge of ``mask`` (:func:`reach_mask`) drawn on it, inside the image;
    ``rgb`` itself is not modified."""
    out = rgb.copy()
    h, w = mask.shape
    unit = max(1.0, min(h, w) / 1080.0)
    thick = max(1, int(round(2 * unit)))
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    layer = np.zeros((h, w), np.uint8)
    cv2.drawContours(layer, contours, -1, 255, thick, cv2.LINE_AA)
    border = thick + 1
    layer[:border, :] = 0
    layer[-border:, :] = 0
    layer[:, :border] = 0
    layer[:, -border:] = 0
    alpha = (layer.astype(np.float32) / 255.0)[..., None]
    blended = out.astype(np.float32) * (1 - alpha) + np.array(REACH_COLOUR) * alpha
    return blended.round().astype(np.uint8)
