"""Render the overhead camera's image of a simulated cell.

pybullet's CPU renderer (``ER_TINY_RENDERER``, with shadows) draws the table, hubs, plugs
and objects from the calibrated camera; its depth buffer, turned into metric depth, is kept.
Cables have no visual shape in the world: each is drawn here as a smooth shaded tube along a
cubic spline through its chain's joints, pixel by pixel (exact distance to the centreline,
anti-aliased edge, brighter top, darker rim, a faint contact shadow on what lies under it),
and depth-tested against the buffer, so objects and hubs lying over a cable hide it and the
upper cable wins at a crossing. The spline is split into short pieces, each depth-tested on
its own, so that a cable crossing itself is drawn right too. Optional table texture
("background clutter") and sensor noise come from the generator passed in.

pybullet's part of the picture does not depend on the cables (they have no visual shape), so
a :class:`SceneLayerCache` passed to :func:`render` keeps it, with the table's texture, and
draws only the cables and the noise anew while nothing pybullet draws has moved: such a
1080p frame took 0.36 s against 1.39 s for a full render (``python run.py bench-sim``).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial import cKDTree

from app.sim.camera import Camera
from app.sim.pybullet_quiet import p
from app.sim.world import SimWorld, smooth_centreline

logger = logging.getLogger(__name__)

SPLINE_STEP_M = 0.00025
"""Sampling step of a cable's spline for drawing (about 0.45 px at 18 px/cm)."""
_PIECE_SAMPLES = 80
"""Samples per separately depth-tested piece of a cable (2 cm)."""
_PIECE_MARGIN = 24
"""Samples of the neighbouring pieces each piece also looks at (longer than the radius)."""
_DEPTH_TOLERANCE_M = 1e-4
_SHADOW_WIDTHS = 0.9
"""Reach of a cable's contact shadow beyond its edge, in radii."""
_SHADOW_DEPTH = 0.35
"""Darkening of the table right at a cable's edge."""


def _scene(world: SimWorld, camera: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """pybullet's RGB (float, H x W x 3), metric depth and segmentation of the scene."""
    r = world.cell.render
    _, _, rgba, depth, seg = p.getCameraImage(
        camera.width,
        camera.height,
        camera.view_matrix(),
        camera.projection_matrix(),
        renderer=p.ER_TINY_RENDERER,
        shadow=1,
        lightDirection=list(r.light_direction),
        lightAmbientCoeff=r.ambient,
        lightDiffuseCoeff=r.diffuse,
        lightSpecularCoeff=r.specular,
        physicsClientId=world.client,
    )
    shape = (camera.height, camera.width)
    rgb = np.reshape(np.asarray(rgba, dtype=np.uint8), (*shape, 4))[..., :3].astype(np.float32)
    z = camera.linear_depth(np.reshape(np.asarray(depth, dtype=np.float32), shape))
    return rgb, z.astype(np.float32), np.reshape(np.asarray(seg), shape)


def _drawn_state(world: SimWorld) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
    """What pybullet draws, as (body ids, positions (n, 3), orientations and joint angles):
    every body but the cable links, with its base pose and its joints' positions."""
    c = world.client
    links = {b for cab in world.cables for b in cab.links}
    ids = tuple(
        b
        for b in (
            p.getBodyUniqueId(k, physicsClientId=c)
            for k in range(p.getNumBodies(physicsClientId=c))
        )
        if b not in links
    )
    pos: list[tuple[float, ...]] = []
    rest: list[float] = []
    for b in ids:
        xyz, orn = p.getBasePositionAndOrientation(b, physicsClientId=c)
        pos.append(xyz)
        rest.extend(orn)
        n = p.getNumJoints(b, physicsClientId=c)
        if n:
            rest.extend(s[0] for s in p.getJointStates(b, range(n), physicsClientId=c))
    return ids, np.array(pos, np.float64).reshape(-1, 3), np.array(rest, np.float64)


@dataclass
class SceneLayerCache:
    """pybullet's picture of one world through one camera (RGB, metric depth, segmentation),
    reused while every body it draws lies within ``tolerance_m`` of where it was drawn and
    turned by less than ``tolerance_rad`` (quaternion components and joint angles), and the
    table's texture, drawn once per world: a table does not change between frames."""

    tolerance_m: float = 1e-4
    tolerance_rad: float = 1e-4
    hits: int = 0
    misses: int = 0
    _state: tuple[tuple[int, ...], np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    _layer: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    _key: tuple | None = field(default=None, repr=False)
    texture: np.ndarray | None = field(default=None, repr=False)

    def scene(self, world: SimWorld, camera: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`_scene`'s (RGB, depth, segmentation), from the cache when nothing drawn moved;
        copies the caller may draw on (the cables go into the RGB and the depth)."""
        key = (
            world.client,
            camera.width,
            camera.height,
            tuple(camera.view_matrix()),
            tuple(camera.projection_matrix()),
        )
        state = _drawn_state(world)
        if self._unchanged(key, state):
            self.hits += 1
        else:
            self.misses += 1
            if key != self._key:
                self.texture = None  # another world or camera: its own table
            self._layer, self._state, self._key = _scene(world, camera), state, key
        assert self._layer is not None
        rgb, depth, seg = self._layer
        return rgb.copy(), depth.copy(), seg

    def _unchanged(self, key: tuple, state: tuple[tuple[int, ...], np.ndarray, np.ndarray]) -> bool:
        if self._state is None or key != self._key:
            return False
        ids, pos, rest = state
        old_ids, old_pos, old_rest = self._state
        return (
            ids == old_ids
            and rest.shape == old_rest.shape
            and float(np.abs(pos - old_pos).max(initial=0.0)) <= self.tolerance_m
            and float(np.abs(rest - old_rest).max(initial=0.0)) <= self.tolerance_rad
        )


def _texture(rng: np.random.Generator, shape: tuple[int, int], sigma_px: float) -> np.ndarray:
    """Zero-mean table texture in -1..1 (soft blotches and fine grain)."""
    small = (max(2, int(shape[0] / sigma_px * 4)), max(2, int(shape[1] / sigma_px * 4)))
    blotch = rng.standard_normal(small).astype(np.float32)
    blotch = cv2.resize(blotch, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)
    blotch = cv2.GaussianBlur(blotch, (0, 0), sigma_px / 2)
    blotch /= max(1e-6, float(np.abs(blotch).max()))
    grain = cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), 0.8)
    grain /= max(1e-6, float(np.abs(grain).max()))
    return np.clip(0.8 * blotch + 0.3 * grain, -1.0, 1.0)


def _draw_piece(
    out: np.ndarray,
    zbuf: np.ndarray,
    uv: np.ndarray,
    depth: np.ndarray,
    core: tuple[int, int],
    radius_m: float,
    camera: Camera,
    colour: np.ndarray,
    rim: float,
    top: float,
) -> None:
    """Draw the pixels whose nearest spline sample lies in ``core`` (a piece of the cable)."""
    rad = radius_m * camera.k[0, 0] / depth
    reach = float(rad.max()) * (1.0 + _SHADOW_WIDTHS) + 1.0
    a, b = core
    x0 = max(0, int(np.floor(uv[a:b, 0].min() - reach)))
    x1 = min(camera.width - 1, int(np.ceil(uv[a:b, 0].max() + reach)))
    y0 = max(0, int(np.floor(uv[a:b, 1].min() - reach)))
    y1 = min(camera.height - 1, int(np.ceil(uv[a:b, 1].max() + reach)))
    if x1 < x0 or y1 < y0:
        return
    ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
    pix = np.column_stack([xs.ravel(), ys.ravel()]).astype(float)
    dist, idx = cKDTree(uv).query(pix)
    mine = (idx >= a) & (idx < b) & (dist <= rad[idx] * (1.0 + _SHADOW_WIDTHS) + 0.5)
    if not np.any(mine):
        return
    px, py = xs.ravel()[mine], ys.ravel()[mine]
    dist, idx = dist[mine], idx[mine]
    r_px = rad[idx]
    d = dist / r_px
    nz = np.sqrt(np.clip(1.0 - d * d, 0.0, 1.0))
    surface = depth[idx] - radius_m * nz
    behind = zbuf[py, px]
    cover = np.clip(r_px + 0.5 - dist, 0.0, 1.0)
    # contact shadow on whatever lies lower than the cable's centre, just outside its edge
    shade = (d > 1.0) & (behind > depth[idx])
    fall = 1.0 - _SHADOW_DEPTH * np.clip(1.0 - (d - 1.0) / _SHADOW_WIDTHS, 0.0, 1.0)
    out[py[shade], px[shade]] *= fall[shade, None]
    vis = (cover > 0) & (surface < behind - _DEPTH_TOLERANCE_M)
    px, py, cover, nz, surface = px[vis], py[vis], cover[vis], nz[vis], surface[vis]
    bright = rim + (top - rim) * np.sqrt(nz)
    c = cover[:, None]
    out[py, px] = out[py, px] * (1.0 - c) + (colour[None, :] * bright[:, None]) * c
    solid = cover >= 0.5
    zbuf[py[solid], px[solid]] = surface[solid]


def draw_cables(out: np.ndarray, zbuf: np.ndarray, world: SimWorld, camera: Camera) -> None:
    """Draw every cable of the world into ``out`` (float RGB), depth-tested against ``zbuf``."""
    r = world.cell.render
    radius = world.cell.cable.radius_m
    colour = np.array(world.cell.cable.colour_rgb, dtype=np.float32) * 255.0
    for joints in world.all_cable_points():
        curve = smooth_centreline(joints, SPLINE_STEP_M)
        uv, depth = camera.project(curve)
        n = len(curve)
        for a in range(0, n, _PIECE_SAMPLES):
            b = min(n, a + _PIECE_SAMPLES)
            lo, hi = max(0, a - _PIECE_MARGIN), min(n, b + _PIECE_MARGIN)
            _draw_piece(
                out,
                zbuf,
                uv[lo:hi],
                depth[lo:hi],
                (a - lo, b - lo),
                radius,
                camera,
                colour,
                r.cable_rim_brightness,
                r.cable_top_brightness,
            )


def render(
    world: SimWorld,
    camera: Camera,
    rng: np.random.Generator,
    textured: bool = False,
    cache: SceneLayerCache | None = None,
) -> np.ndarray:
    """The camera's RGB uint8 image (H x W x 3) of the world, cables drawn as smooth tubes.

    ``textured``: the table gets a blotchy texture (background clutter). The robot, if any,
    must already be out of the camera's view. ``cache``: keeps pybullet's part of the picture
    and the texture between calls (the frames of one world through one camera).
    """
    t0 = time.perf_counter()
    out, zbuf, seg = _scene(world, camera) if cache is None else cache.scene(world, camera)
    cell = world.cell
    if textured and cell.background.texture_strength > 0:
        tex = None if cache is None else cache.texture
        if tex is None:  # the cache drops it for another world or camera
            plane_depth = float(np.median(zbuf[seg == world.table]))
            sigma = cell.background.blotch_size_m * camera.px_per_m(plane_depth)
            tex = _texture(rng, zbuf.shape, sigma) * cell.background.texture_strength
            if cache is not None:
                cache.texture = tex
        table = seg == world.table
        out[table] += tex[table, None]
    t1 = time.perf_counter()
    draw_cables(out, zbuf, world, camera)
    if cell.render.noise_sigma > 0:
        out += rng.standard_normal(out.shape).astype(np.float32) * cell.render.noise_sigma
    image = np.clip(np.rint(out), 0, 255).astype(np.uint8)
    logger.debug(
        "rendered %dx%d: scene %.2f s, cables %.2f s",
        camera.width,
        camera.height,
        t1 - t0,
        time.perf_counter() - t1,
    )
    return image
