"""Foreground objects from the image alone (app/perception/objects.py), and the cables they hide.

The scenes are the synthetic generator's cables and hubs, drawn without blur or noise, with
objects painted over them in OpenCV (a box's top and a darker side face, a cylinder with a
shaded top), and then blurred and noised, so that the objects hide the cables under them as
real ones do.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from app.output.overlay import OBJECT_COLOUR, draw_overlay
from app.output.traces_json import traces_document
from app.perception.hubs import detect_hubs
from app.perception.objects import SceneObject, detect_objects
from app.perception.pipeline import perceive
from app.perception.segmentation import segment_cables
from app.scenes.synthetic import render_paths, render_scene, tier_spec
from app.sim.sim_scene import render_sim_scene
from tests.perception.conftest import hubs_for, spec, wave

# Soft colours like the simulator's, and the white, grey and dark objects of real scenes.
PALE_PINK = (250, 214, 222)
PALE_BLUE = (205, 225, 250)
LIGHT_GREY = (236, 236, 234)
PALE_YELLOW = (246, 238, 190)
LAVENDER = (190, 160, 212)
GREEN = (150, 205, 150)
SALMON = (217, 140, 128)
WHITE = (246, 246, 240)
GREY = (128, 128, 132)


def box(cx: float, cy: float, w: float, h: float, angle_deg: float) -> np.ndarray:
    """Corners of a rotated rectangle."""
    return cv2.boxPoints(((cx, cy), (w, h), angle_deg)).astype(np.float64)


def ell(cx: float, cy: float, w: float, h: float, arm: float, angle_deg: float) -> np.ndarray:
    """An L-shaped outline (a bracket): ``w`` x ``h`` overall, arms ``arm`` thick, rotated."""
    pts = np.array([[0, 0], [w, 0], [w, arm], [arm, arm], [arm, h], [0, h]], float)
    pts -= pts.mean(axis=0)
    a = math.radians(angle_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return pts @ rot.T + (cx, cy)


def disc(cx: float, cy: float, r: float, n: int = 48) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1)


def paint(image: np.ndarray, outline: np.ndarray, colour: tuple[int, int, int], side_px: float):
    """An object over the cables: its outline in a darker shade (the side faces a camera sees
    a little of), and its top inset by ``side_px`` in ``colour``, a little lighter at the
    centre."""
    dark = tuple(int(0.72 * c) for c in colour)
    pts = np.round(outline * 16).astype(np.int32)
    cv2.fillPoly(image, [pts], dark, cv2.LINE_AA, 4)
    centre = outline.mean(axis=0)
    top = centre + (outline - centre) * (1 - side_px / max(np.ptp(outline, axis=0).min(), 1))
    top = top + (-0.4 * side_px, -0.6 * side_px)
    cv2.fillPoly(image, [np.round(top * 16).astype(np.int32)], colour, cv2.LINE_AA, 4)
    glow = np.zeros(image.shape[:2], np.float32)
    cv2.fillPoly(
        glow, [np.round((centre + 0.5 * (top - centre)) * 16).astype(np.int32)], 1.0, cv2.LINE_AA, 4
    )
    glow = cv2.GaussianBlur(glow, (0, 0), max(1.0, 0.2 * np.ptp(outline, axis=0).min()))
    lit = image.astype(np.float32) + 18.0 * glow[..., None]
    image[:] = np.clip(lit, 0, 255).astype(np.uint8)


def finish(image: np.ndarray, blur_px: float, noise: float, seed: int) -> np.ndarray:
    out = image.astype(np.float32)
    if blur_px > 0:
        out = cv2.GaussianBlur(out, (0, 0), blur_px)
    out += np.random.default_rng(seed).normal(0.0, noise, out.shape).astype(np.float32)
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def scene_with_objects(
    paths: list[np.ndarray],
    objects: list[tuple[np.ndarray, tuple[int, int, int]]],
    width: int,
    height: int,
    cable_px: float,
    polarity: str = "light_on_dark",
    seed: int = 0,
    blur_px: float = 0.7,
    noise: float = 2.0,
    hubs: bool = True,
    **look,
) -> np.ndarray:
    s = spec(width, height, cable_px, polarity=polarity, blur_sigma=0.0, noise_sigma=0.0, **look)
    boxes = hubs_for(width, height, cable_px) if hubs else None
    image = render_paths(paths, s, seed=seed, hubs=boxes).image.copy()
    for outline, colour in objects:
        paint(image, outline, colour, side_px=1.2 * cable_px)
    return finish(image, blur_px, noise, seed)


def iou(a: np.ndarray, b: np.ndarray, shape: tuple[int, int]) -> float:
    ma, mb = np.zeros(shape, np.uint8), np.zeros(shape, np.uint8)
    cv2.fillPoly(ma, [np.round(a).astype(np.int32)], 1)
    cv2.fillPoly(mb, [np.round(b).astype(np.int32)], 1)
    return float((ma & mb).sum() / max((ma | mb).sum(), 1))


def find(cfg, rgb: np.ndarray) -> tuple[SceneObject, ...]:
    seg = segment_cables(rgb, cfg.segmentation)
    return detect_objects(rgb, seg, detect_hubs(seg, cfg.hubs), cfg.objects)


def three_cables(width: int, height: int, cable_px: float) -> list[np.ndarray]:
    """Three calm cables from the left hub to the right one, plugged in four widths apart,
    fanning out to run well apart across the table."""
    hubs = hubs_for(width, height, cable_px)
    x0, x1 = hubs[0][2], hubs[1][0]
    cy, gap = height / 2, 0.22 * height
    x = np.linspace(x0, x1, 800)
    t = (x - x0) / (x1 - x0)

    def smoothstep(v: np.ndarray) -> np.ndarray:
        v = np.clip(v, 0.0, 1.0)
        return v * v * (3 - 2 * v)

    # 0 at the hubs (where the cables leave them straight), 1 over the middle.
    envelope = smoothstep(t / 0.25) * smoothstep((1 - t) / 0.25)
    paths = []
    for k, (amp, periods, phase) in enumerate(
        ((0.08, 1.0, 0.0), (0.06, 1.5, 0.7), (0.08, 1.0, 2.0))
    ):
        y_end, y_mid = cy + (k - 1) * 4 * cable_px, cy + (k - 1) * gap
        y = y_end + (y_mid - y_end) * envelope
        y += amp * height * envelope * np.sin(2 * np.pi * periods * t + phase)
        paths.append(np.stack([x, y], axis=1))
    return paths


def on_path(path: np.ndarray, share: float) -> tuple[float, float]:
    p = path[int(share * (len(path) - 1))]
    return float(p[0]), float(p[1])


def assert_matched(found, drawn, shape, min_iou=0.75):
    """Every drawn object found once (the found outline against the drawn one's convex hull),
    and nothing else."""
    hulls = [cv2.convexHull(np.asarray(d, np.float32)).reshape(-1, 2) for d in drawn]
    scores = np.array([[iou(d, f.polygon, shape) for f in found] for d in hulls])
    assert len(found) == len(drawn), f"{len(found)} objects found for {len(drawn)}: {scores}"
    assert (scores.max(axis=1) >= min_iou).all(), scores
    assert len(set(scores.argmax(axis=1))) == len(drawn), scores


# ---------------------------------------------------------------------------------------------
# What is an object
# ---------------------------------------------------------------------------------------------


def objects_for(polarity: str, paths: list[np.ndarray], u: float):
    """Objects of many colours lying on the cables (outline, colour)."""
    if polarity == "light_on_dark":
        return [
            (box(*on_path(paths[0], 0.3), 16 * u, 11 * u, 25.0), LAVENDER),
            (disc(*on_path(paths[1], 0.5), 7 * u), GREEN),
            (disc(*on_path(paths[2], 0.7), 8 * u), WHITE),
            (disc(*on_path(paths[2], 0.3), 6 * u), SALMON),
            (box(*on_path(paths[0], 0.72), 10 * u, 10 * u, 45.0), GREY),
        ]
    # On the light table, objects lighter than it (one of them no rectangle). Anything darker
    # there of a hub's size is a hub to this system: detect_hubs takes it for one (rectangles,
    # discs, even L shapes), and detect_objects leaves dark rectangles to the hubs.
    return [
        (box(*on_path(paths[0], 0.3), 16 * u, 11 * u, 25.0), PALE_PINK),
        (disc(*on_path(paths[1], 0.5), 7 * u), PALE_BLUE),
        (disc(*on_path(paths[2], 0.7), 8 * u), WHITE),
        (box(*on_path(paths[0], 0.72), 14 * u, 14 * u, 45.0), LIGHT_GREY),
        (ell(*on_path(paths[2], 0.3), 20 * u, 16 * u, 8 * u, 30.0), PALE_YELLOW),
    ]


@pytest.mark.parametrize(
    ("polarity", "cable_px", "size", "blur_px", "noise"),
    [
        ("light_on_dark", 9.0, (1280, 720), 0.7, 2.0),
        ("dark_on_light", 9.0, (1280, 720), 0.7, 2.0),
        ("light_on_dark", 4.0, (640, 360), 0.5, 1.5),
        ("dark_on_light", 14.0, (1920, 1080), 1.0, 3.0),
        ("light_on_dark", 6.0, (960, 540), 2.0, 7.0),  # heavy blur and noise
        ("dark_on_light", 6.0, (960, 540), 2.0, 7.0),
    ],
)
def test_objects_of_every_colour_are_found_on_both_tables(
    cfg, polarity, cable_px, size, blur_px, noise
):
    """Coloured, white and grey objects lying on the cables, at several scales, both table
    polarities, with blur and noise: each found once, nothing else."""
    width, height = size
    u = cable_px
    paths = three_cables(width, height, u)
    drawn = objects_for(polarity, paths, u)
    rgb = scene_with_objects(
        paths, drawn, width, height, u, polarity, seed=3, blur_px=blur_px, noise=noise
    )
    found = find(cfg, rgb)
    # IoU >= 0.65: a light object's darker side face can be the table's own colour, and so
    # invisible (a seed sweep gives 0.66-0.97; most are above 0.8).
    assert_matched(found, [d for d, _ in drawn], rgb.shape[:2], min_iou=0.65)
    assert [o.id for o in found] == list(range(len(found)))


def test_an_object_on_a_textured_table_is_found(cfg):
    w, h, u = 960, 540, 6.0
    paths = three_cables(w, h, u)
    drawn = [(box(*on_path(paths[1], 0.45), 15 * u, 10 * u, 15.0), SALMON)]
    rgb = scene_with_objects(paths, drawn, w, h, u, texture_strength=14.0, seed=5)
    assert_matched(find(cfg, rgb), [drawn[0][0]], rgb.shape[:2])


@pytest.mark.parametrize("polarity", ["light_on_dark", "dark_on_light"])
@pytest.mark.parametrize("tier", [1, 4])
def test_no_objects_on_a_clean_scene(cfg, polarity, tier):
    """Cables, crossings, tangential overlaps, hubs and plugs: none of them is an object."""
    rgb = render_scene(tier_spec(tier, width=960, height=540, polarity=polarity), seed=2).image
    assert find(cfg, rgb) == ()


@pytest.mark.parametrize("polarity", ["light_on_dark", "dark_on_light"])
def test_no_objects_on_a_blotchy_table(cfg, polarity):
    """A textured table with blotches, uneven light and a vignette holds no object."""
    s = tier_spec(
        3,
        width=960,
        height=540,
        polarity=polarity,
        texture_strength=25.0,
        lighting_gradient=0.3,
        vignette=0.3,
    )
    for seed in (0, 1):
        assert find(cfg, render_scene(s, seed=seed).image) == (), f"seed {seed}"


def test_hubs_are_never_objects_even_when_tracing_from_given_starts(cfg):
    """Hubs are dark rectangles several widths across, with light plugs beside them: they are
    no objects, also when the user gives the start points (and so no hubs are reported)."""
    w, h, u = 960, 540, 6.0
    paths = three_cables(w, h, u)
    rgb = scene_with_objects(paths, [], w, h, u, "dark_on_light", seed=8)
    assert find(cfg, rgb) == ()
    result = perceive(rgb, cfg, starts=[tuple(p[0]) for p in paths])
    assert result.objects == ()


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("polarity", ["light_on_dark", "dark_on_light"])
def test_cables_side_by_side_are_not_an_object(cfg, n, polarity):
    """Two or three touching parallel cables, long and curved, blurred: still only cables."""
    w, h, u = 960, 540, 6.0
    hubs = hubs_for(w, h, u)
    x0, x1 = hubs[0][2], hubs[1][0]
    base = wave(x0, x1, h / 2, 0.12 * h, 1.0)
    tangent = np.gradient(base, axis=0)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    # Touching (one width apart) over the middle, fanning out to their connectors at the ends.
    t = np.linspace(0, 1, len(base))[:, None]
    spread = 1.0 + 3.0 * (np.abs(2 * t - 1) ** 6)
    paths = [base + normal * (k - (n - 1) / 2) * u * spread for k in range(n)]
    rgb = scene_with_objects(paths, [], w, h, u, polarity, seed=4, blur_px=1.2)
    assert find(cfg, rgb) == ()


def test_object_geometry_is_that_of_the_object(cfg):
    """Centre, sides, area and short axis of a rotated box, from its outline."""
    w, h, u = 960, 540, 6.0
    paths = three_cables(w, h, u)
    cx, cy = on_path(paths[1], 0.5)
    long_px, short_px, angle = 22 * u, 12 * u, 30.0
    rgb = scene_with_objects(paths, [(box(cx, cy, long_px, short_px, angle), GREEN)], w, h, u)
    (obj,) = find(cfg, rgb)
    assert math.dist(obj.centre_xy, (cx, cy)) < u
    assert obj.long_side_px == pytest.approx(long_px, rel=0.12)
    assert obj.short_side_px == pytest.approx(short_px, rel=0.12)
    assert obj.area_px == pytest.approx(long_px * short_px, rel=0.15)
    # cv2's (w, h, angle) box: w lies along angle, so the short side (h) is at angle + 90.
    expected = (math.cos(math.radians(angle + 90)), math.sin(math.radians(angle + 90)))
    assert math.hypot(*obj.short_axis) == pytest.approx(1.0)
    assert abs(np.dot(obj.short_axis, expected)) > 0.98
    assert obj.polygon.ndim == 2 and obj.polygon.shape[1] == 2


def test_objects_are_reported_in_an_image_without_cables(cfg):
    h, w = 480, 640
    rgb = np.full((h, w, 3), (60, 62, 58), np.uint8)
    outline = box(320, 240, 140, 90, 20.0)
    paint(rgb, outline, LAVENDER, side_px=8)
    rgb = finish(rgb, 0.7, 2.0, seed=1)
    result = perceive(rgb, cfg)
    assert result.cables == ()
    assert len(result.objects) == 1
    assert iou(result.objects[0].polygon, outline, (h, w)) > 0.8
    assert result.objects[0].occludes == ()


# ---------------------------------------------------------------------------------------------
# Which cables an object hides
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def occlusion_scene(cfg):
    """Three cables between the hubs; a box on the top one, a cylinder on the bottom one, a box
    on bare table a few widths from the middle one, and a box on a loose piece of cable that
    no trace starts from."""
    w, h, u = 960, 540, 6.0
    paths = three_cables(w, h, u)
    loose = np.stack([np.linspace(0.35 * w, 0.65 * w, 200), np.full(200, 0.93 * h)], axis=1)
    mid = on_path(paths[1], 0.7)
    drawn = [
        (box(*on_path(paths[0], 0.4), 14 * u, 10 * u, 20.0), LAVENDER),
        (disc(*on_path(paths[2], 0.55), 6.5 * u), WHITE),
        (box(mid[0], mid[1] - 12 * u, 12 * u, 9 * u, 0.0), GREEN),  # 7.5 widths off the cable
        (box(0.5 * w, 0.93 * h, 11 * u, 8 * u, -5.0), SALMON),
    ]
    rgb = scene_with_objects([*paths, loose], drawn, w, h, u, seed=6)
    return paths, drawn, rgb, perceive(rgb, cfg)


def test_occludes_lists_exactly_the_cables_that_run_under_an_object(occlusion_scene):
    paths, drawn, rgb, result = occlusion_scene
    assert_matched(result.objects, [d for d, _ in drawn], rgb.shape[:2])

    def connectors_of(path):
        """The ids of the connectors at the two ends of a true cable."""
        return {
            c.id
            for c in result.connectors
            if min(math.dist(c.xy, path[0]), math.dist(c.xy, path[-1])) < 2 * 6.0
        }

    cable_ids = [connectors_of(p) for p in paths]
    assert all(len(ids) == 2 for ids in cable_ids), cable_ids

    def object_at(outline):
        return max(result.objects, key=lambda o: iou(o.polygon, outline, rgb.shape[:2]))

    # Each is hidden from both its ends, and no other trace is named.
    assert set(object_at(drawn[0][0]).occludes) == cable_ids[0]
    assert set(object_at(drawn[1][0]).occludes) == cable_ids[2]
    assert object_at(drawn[2][0]).occludes == ()
    # The loose cable has no trace, but the object on it hides a cable all the same.
    assert object_at(drawn[3][0]).occludes == ()
    assert [object_at(d).hides_cable for d, _ in drawn] == [True, True, False, True]


def test_objects_are_in_the_result_timing_json_and_overlay(occlusion_scene):
    _, _, rgb, result = occlusion_scene
    t = result.timing_s
    assert t["objects"] > 0.0
    assert t["total"] >= t["segmentation"] + t["connectors"] + t["tracing"] + t["objects"] - 1e-6

    doc = traces_document(result, "scene.png")
    assert [o["id"] for o in doc["objects"]] == [o.id for o in result.objects]
    for entry, obj in zip(doc["objects"], result.objects, strict=True):
        assert entry["occludes"] == list(obj.occludes)
        assert entry["hides_cable"] is obj.hides_cable
        poly = np.asarray(entry["polygon"], float)
        assert poly.shape == obj.polygon.shape and np.allclose(poly, obj.polygon, atol=0.01)

    overlay = draw_overlay(rgb, result)
    yellow = np.all(overlay == np.array(OBJECT_COLOUR, np.uint8), axis=2)
    for obj in result.objects:
        x, y = np.round(obj.polygon[0]).astype(int)
        window = yellow[max(0, y - 3) : y + 4, max(0, x - 3) : x + 4]
        assert window.any(), f"object {obj.id} is not outlined"


# ---------------------------------------------------------------------------------------------
# The simulator's renderer
# ---------------------------------------------------------------------------------------------


def test_objects_found_in_a_simulated_scene(cfg):
    """The simulated cell's boxes and cylinders on the cables (tier 1, seed 0): each true
    object is matched by one found object with IoU >= 0.5, and nothing else is found."""
    rgb, gt = render_sim_scene(1, 0, "foreground")
    true = [np.asarray(o["polygon"], float) for o in gt["objects"]]
    assert true
    assert_matched(find(cfg, rgb), true, rgb.shape[:2], min_iou=0.5)
