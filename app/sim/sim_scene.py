"""Random simulated scenes: a tier's cable layout laid in the pybullet cell, settled, rendered.

The cable layout (hubs, connectors, centrelines with the tier's crossing statistics) comes
from the synthetic generator :mod:`app.scenes.synthetic`, drawn for an image with the
workspace's aspect ratio and mapped onto the workspace in metres, scaled so that the
generator's nominal cable (180 cm) has the configured cable length. The map keeps the
picture's orientation: the generator's image top is the table's far side (+x), its right the
robot's right (-y), as the overhead camera sees it. Each cable's chain is as long as its
centreline (0.62-1.02 of the nominal length). Foreground objects are dropped on random
points of the cables; "background" clutter textures the table and lays distractors on it
(white cable ties, pale labels, dark screws) clear of the cables.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from app.scenes import synthetic
from app.sim.camera import Camera, CameraConfig, load_camera_config
from app.sim.cell_config import CellConfig, load_cell_config
from app.sim.ground_truth import scene_ground_truth
from app.sim.scene_render import render
from app.sim.world import Hub, ObjectSpec, SimWorld, WorldError, smooth_centreline

logger = logging.getLogger(__name__)

CLUTTER = ("none", "foreground", "background")
_LAYOUT_WIDTH_PX = 1920
"""Width of the generator's image the layout is drawn in (it scales with the image)."""
_OBJECT_TRIES = 200
_OBJECT_ARC_RANGE = (0.15, 0.85)
"""Objects are dropped on this stretch of a cable (as shares of its length)."""


@dataclass(frozen=True)
class Layout:
    """Hub centres and cable centrelines on the table, world frame, metres."""

    hubs: tuple[Hub, ...]
    centrelines_xy: tuple[np.ndarray, ...]
    spec: synthetic.SceneSpec


def layout_spec(tier: int, cell: CellConfig, n_cables: int | None = None) -> synthetic.SceneSpec:
    """The generator's spec of a tier, in an image with the workspace's aspect ratio.

    ``n_cables`` overrides the tier's count (the stress tier: 6 or 8 cables, with four hubs
    from ``hubs.four_hubs_from_cables`` on, crossings and overlaps scaled from tier 4).
    """
    ws = cell.workspace
    aspect = (ws.x_max_m - ws.x_min_m) / (ws.y_max_m - ws.y_min_m)
    height = round(_LAYOUT_WIDTH_PX * aspect)
    if n_cables is None:
        return synthetic.tier_spec(tier, width=_LAYOUT_WIDTH_PX, height=height)
    base = synthetic.tier_spec(4)
    return synthetic.tier_spec(
        tier,
        width=_LAYOUT_WIDTH_PX,
        height=height,
        n_cables=n_cables,
        n_hubs=4 if n_cables >= cell.hubs.four_hubs_from_cables else 2,
        crossings_target=round(base.crossings_target * n_cables / base.n_cables),
        tangential_target=round(base.tangential_target * n_cables / base.n_cables),
    )


def draw_layout(spec: synthetic.SceneSpec, cell: CellConfig, rng: np.random.Generator) -> Layout:
    """Draw hubs and centrelines with the generator and map them onto the table."""
    lay = synthetic._layout(spec, rng)
    dense, _ = synthetic._generate_cables(spec, lay, rng)
    scale = cell.cable.length_m / (synthetic.CABLE_LENGTH_CM * spec.px_per_cm)
    cx, cy = cell.workspace.centre_xy
    u0, v0 = (spec.width - 1) / 2, (spec.height - 1) / 2

    def to_world(uv: np.ndarray) -> np.ndarray:
        uv = np.atleast_2d(uv)
        return np.column_stack([cx - (uv[:, 1] - v0) * scale, cy - (uv[:, 0] - u0) * scale])

    across = cell.hubs.across_m
    hubs = []
    for x0, y0, x1, y1 in lay.hubs:
        left = x0 + x1 < spec.width
        inner = to_world(np.array([x1 + 1.0 if left else x0 - 1.0, 0.5 * (y0 + y1)]))[0]
        hubs.append(Hub(float(inner[0]), float(inner[1] + (across / 2 if left else -across / 2))))
    return Layout(tuple(hubs), tuple(to_world(d) for d in dense), spec)


def _object_specs(world: SimWorld, layout: Layout, rng: np.random.Generator) -> list[ObjectSpec]:
    """Foreground objects on random points of the settled cables, clear of hubs and each other."""
    ob = world.cell.objects
    count = int(rng.integers(ob.count_min, ob.count_max + 1))
    cables = world.all_cable_points()
    hubs = np.array([[h.x_m, h.y_m] for h in layout.hubs])
    specs: list[ObjectSpec] = []
    for _ in range(_OBJECT_TRIES):
        if len(specs) == count:
            break
        pts = cables[int(rng.integers(len(cables)))]
        k = int(rng.uniform(*_OBJECT_ARC_RANGE) * (len(pts) - 1))
        xy = pts[k, :2]
        taken = np.array([[s.x_m, s.y_m] for s in specs]).reshape(-1, 2)
        if np.any(np.hypot(*(np.vstack([hubs, taken]) - xy).T) < ob.clearance_m):
            continue
        kind = "cylinder" if rng.random() < ob.cylinder_share else "box"
        sx = float(rng.uniform(ob.size_min_m, ob.size_max_m))
        sy = sx if kind == "cylinder" else float(rng.uniform(ob.size_min_m, ob.size_max_m))
        specs.append(
            ObjectSpec(
                kind=kind,
                x_m=float(xy[0]),
                y_m=float(xy[1]),
                yaw_rad=float(rng.uniform(0.0, np.pi)),
                size_xy_m=(sx, sy),
                height_m=float(rng.uniform(ob.height_min_m, ob.height_max_m)),
                colour_rgb=ob.colours_rgb[int(rng.integers(len(ob.colours_rgb)))],
            )
        )
    if len(specs) < count:
        logger.warning("placed %d of %d objects: no more room clear of hubs", len(specs), count)
    return specs


#: Heights of the distractors: a cable tie, a label, a screw head.
_TIE_HEIGHT_M = 0.0015
_LABEL_HEIGHT_M = 0.0005
_SCREW_HEIGHT_M = 0.003
#: Distractors keep this far inside the workspace's edges.
_DISTRACTOR_MARGIN_M = 0.03


def _distractor_specs(
    world: SimWorld, layout: Layout, rng: np.random.Generator
) -> list[ObjectSpec]:
    """Cable ties, labels and screws at random places of the workspace, clear of the cables,
    the hubs and each other (see ``background`` in cell.yaml)."""
    bg, ws = world.cell.background, world.cell.workspace
    count = int(rng.integers(bg.distractor_count_min, bg.distractor_count_max + 1))
    lines = cKDTree(
        np.vstack([smooth_centreline(pts, 0.001)[:, :2] for pts in world.all_cable_points()])
    )
    hubs = np.array([[h.x_m, h.y_m] for h in layout.hubs])
    clear = bg.distractor_clearance_m
    specs: list[ObjectSpec] = []
    for _ in range(_OBJECT_TRIES):
        if len(specs) == count:
            break
        kind = ("tie", "label", "screw")[int(rng.integers(3))]
        if kind == "tie":
            size = (float(rng.uniform(*bg.tie_length_m)), bg.tie_width_m)
            shape, height, colour = "box", _TIE_HEIGHT_M, bg.tie_colour_rgb
        elif kind == "label":
            size = (float(rng.uniform(*bg.label_size_m)), float(rng.uniform(*bg.label_size_m)))
            shape, height, colour = "box", _LABEL_HEIGHT_M, bg.label_colour_rgb
        else:
            size = (bg.screw_diameter_m, bg.screw_diameter_m)
            shape, height, colour = "cylinder", _SCREW_HEIGHT_M, bg.screw_colour_rgb
        xy = np.array(
            [
                rng.uniform(ws.x_min_m + _DISTRACTOR_MARGIN_M, ws.x_max_m - _DISTRACTOR_MARGIN_M),
                rng.uniform(ws.y_min_m + _DISTRACTOR_MARGIN_M, ws.y_max_m - _DISTRACTOR_MARGIN_M),
            ]
        )
        yaw = float(rng.uniform(0.0, np.pi))
        reach = 0.5 * float(np.hypot(*size))
        taken = np.array([[d.x_m, d.y_m] for d in specs]).reshape(-1, 2)
        if (
            lines.query(xy)[0] < reach + clear
            or np.any(np.hypot(*(hubs - xy).T) < 0.5 * world.cell.hubs.along_m + reach + 2 * clear)
            or np.any(np.hypot(*(taken - xy).T) < 2 * reach + 2 * clear)
        ):
            continue
        specs.append(ObjectSpec(shape, float(xy[0]), float(xy[1]), yaw, size, height, colour))
    if len(specs) < count:
        logger.warning(
            "placed %d of %d distractors: no more room clear of cables", len(specs), count
        )
    return specs


def build_world(
    layout: Layout,
    cell: CellConfig,
    rng: np.random.Generator,
    objects: bool,
    gui: bool = False,
    robot: bool = False,
    distractors: bool = False,
) -> SimWorld:
    """Build the world of a layout, settle it, drop objects (if asked) and settle again.

    ``robot``: also load the YuMi, parked out of the camera's view. ``distractors``: lay
    cable ties, labels and screws on the bare table (background clutter), after the objects.
    """
    world = SimWorld(cell, gui=gui)
    try:
        if robot:
            world.add_robot()
        for hub in layout.hubs:
            world.add_hub(hub)
        world.add_cables(list(layout.centrelines_xy))
        world.settle()
        if objects:
            for spec in _object_specs(world, layout, rng):
                world.drop_object(spec)
            world.settle()
        if distractors:
            for spec in _distractor_specs(world, layout, rng):
                world.add_distractor(spec)
    except WorldError:
        world.close()
        raise
    return world


def settled_scene_world(
    tier: int,
    seed: int,
    clutter: str,
    cell_cfg: CellConfig,
    n_cables: int | None = None,
    gui: bool = False,
    robot: bool = False,
) -> tuple[SimWorld, np.random.Generator]:
    """The settled world of a random scene, not yet rendered, and the scene's generator with
    the draws of the layout, objects and distractors taken (the render's come next).

    All randomness comes from ``np.random.default_rng(seed)``. ``clutter``: ``"none"``,
    ``"foreground"`` (objects on the cables) or ``"background"`` (a textured table with
    distractors). The caller owns the world (``world.close()``). ``n_cables`` overrides the
    tier's count (see :func:`layout_spec`); ``robot`` loads the parked YuMi; ``gui`` opens
    pybullet's window.
    """
    if clutter not in CLUTTER:
        raise WorldError(f"clutter must be one of {CLUTTER}, got {clutter!r}")
    rng = np.random.default_rng(seed)
    spec = layout_spec(tier, cell_cfg, n_cables)
    layout = draw_layout(spec, cell_cfg, rng)
    world = build_world(
        layout,
        cell_cfg,
        rng,
        objects=clutter == "foreground",
        gui=gui,
        robot=robot,
        distractors=clutter == "background",
    )
    return world, rng


def make_sim_scene(
    tier: int,
    seed: int,
    clutter: str,
    cell_cfg: CellConfig,
    camera_cfg: CameraConfig,
    n_cables: int | None = None,
    gui: bool = False,
    robot: bool = False,
) -> tuple[np.ndarray, dict, SimWorld]:
    """A settled, rendered random scene: (RGB uint8 image, CONTRACTS.md §2 dict, the world);
    see :func:`settled_scene_world` for the arguments. The caller owns the world."""
    world, rng = settled_scene_world(tier, seed, clutter, cell_cfg, n_cables, gui, robot)
    camera = Camera(camera_cfg)
    image = render(world, camera, rng, textured=clutter == "background")
    gt = scene_ground_truth(world, camera, tier=tier, seed=seed)
    return image, gt, world


def render_sim_scene(
    tier: int, seed: int, clutter: str, size: tuple[int, int] | None = None
) -> tuple[np.ndarray, dict]:
    """:func:`make_sim_scene` with the shipped cell and camera files, the world closed after:
    (RGB image, ground truth). ``size`` (width, height) renders with the camera scaled to it;
    it must have the calibrated image's shape."""
    camera_cfg = load_camera_config()
    calibrated = (camera_cfg.image.width_px, camera_cfg.image.height_px)
    if size is not None and tuple(size) != calibrated:
        factor = size[0] / calibrated[0]
        if abs(size[1] - calibrated[1] * factor) > 0.5:
            raise WorldError(
                f"the cell camera renders {calibrated[0]}x{calibrated[1]} or that scaled; "
                f"{size[0]}x{size[1]} has another shape"
            )
        camera_cfg = Camera(camera_cfg).scaled(factor).cfg
    image, gt, world = make_sim_scene(tier, seed, clutter, load_cell_config(), camera_cfg)
    world.close()
    return image, gt
