"""Coloured cables on a coloured table, made from a grey synthetic render.

The synthetic renderer draws in grey. For a look in colour, a scene is rendered with the table
at ``TABLE_LEVEL`` and the cables at ``CABLE_LEVEL`` (:func:`tint_spec`), and then
:func:`tint` colours it: near the cables and their plugs (the ground truth's cable mask, a
pixel wider) the cable colour and the table colour mixed by each pixel's grey level between
the two levels (the antialiased edge), everything else (table, shadows, hubs) in the table
colour; each darker or lighter than them by as much as the render was (rims, shadows, hubs;
the tube's highlight), so that shading, noise, blur and shadows stay as rendered. The ground
truth is the grey scene's.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from app.errors import TraceError
from app.scenes.synthetic import SceneSpec, cable_mask, render_scene

#: The grey levels of the render that :func:`tint` maps to the two colours.
TABLE_LEVEL, CABLE_LEVEL = 70, 200

Colour = tuple[int, int, int]


def tint_spec(spec: SceneSpec) -> SceneSpec:
    """``spec`` with the table and cable grey levels :func:`tint` expects."""
    return dataclasses.replace(spec, table_level=TABLE_LEVEL, cable_level=CABLE_LEVEL)


def tint(image: np.ndarray, ground_truth: dict, cable: Colour, table: Colour) -> np.ndarray:
    """The grey render ``image`` (of a :func:`tint_spec` scene) in colour: RGB uint8."""
    grey = image[..., 0].astype(np.float32)
    # How much of each pixel is cable: its grey level between the two, near the cables and
    # plugs only (the ground truth's mask, a little widened for the antialiased edge).
    near = cv2.dilate(cable_mask(ground_truth), np.ones((3, 3), np.uint8)) > 0
    a = np.where(near, np.clip((grey - TABLE_LEVEL) / (CABLE_LEVEL - TABLE_LEVEL), 0, 1), 0.0)
    a = a[..., None]
    # Darker than the table (rims, shadows, hubs) darkens the table's colour; lighter than
    # the cable (the tube's highlight) lightens the cable's.
    on_table = (
        np.array(table, np.float32) * (np.minimum(grey, TABLE_LEVEL) / TABLE_LEVEL)[..., None]
    )
    on_cable = (
        np.array(cable, np.float32) * (np.maximum(grey, CABLE_LEVEL) / CABLE_LEVEL)[..., None]
    )
    return np.clip((1.0 - a) * on_table + a * on_cable, 0, 255).astype(np.uint8)


def render_look(
    spec: SceneSpec, seed: int, colours: tuple[Colour, Colour] | None
) -> tuple[np.ndarray, dict]:
    """(image, ground truth) of a synthetic scene: as ``spec`` draws it, or with ``colours``
    (cable, table) its :func:`tint_spec` render coloured by :func:`tint`."""
    if colours is None:
        scene = render_scene(spec, seed)
        return scene.image, scene.ground_truth
    scene = render_scene(tint_spec(spec), seed)
    return tint(scene.image, scene.ground_truth, *colours), scene.ground_truth


def parse_colours(text: str) -> tuple[Colour, Colour]:
    """``"R,G,B/R,G,B"`` (the cables' colour, then the table's; 0-255) -> the two colours."""
    parts = text.split("/")
    try:
        colours = [tuple(int(v) for v in p.split(",")) for p in parts]
    except ValueError:
        colours = []
    if len(colours) != 2 or any(len(c) != 3 or not all(0 <= v <= 255 for v in c) for c in colours):
        raise TraceError(
            f"colours must be CABLE/TABLE as R,G,B/R,G,B with values 0-255, got {text!r}"
        )
    cable, table = colours
    return (cable[0], cable[1], cable[2]), (table[0], table[1], table[2])
