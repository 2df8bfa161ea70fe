"""Tests of the synthetic scene generator (app/scenes/synthetic.py)."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from app.errors import TraceError
from app.scenes.synthetic import (
    CABLE_LENGTH_CM,
    PLUG_LENGTH_CM,
    RenderedScene,
    SceneError,
    SceneSpec,
    count_crossings,
    render_paths,
    render_scene,
    tier_spec,
)

GT_KEYS = {
    "width",
    "height",
    "px_per_cm",
    "cable_width_px",
    "cables",
    "hubs",
    "objects",
    "crossings",
    "tangential_crossings",
    "tier",
    "seed",
}
TABLE, CABLE = 50, 220  # fixed grey levels for the colour tests


@pytest.fixture(scope="module")
def tier2() -> RenderedScene:
    return render_scene(tier_spec(2), seed=11)


@pytest.fixture(scope="module")
def light_scene() -> RenderedScene:
    return render_scene(tier_spec(3, table_level=TABLE, cable_level=CABLE), seed=5)


@pytest.fixture(scope="module")
def dark_scene() -> RenderedScene:
    spec = tier_spec(
        3, polarity="dark_on_light", table_level=200, cable_level=40, texture_strength=5
    )
    return render_scene(spec, seed=6)


def _paths(gt: dict) -> list[np.ndarray]:
    return [np.asarray(c["path"], dtype=float) for c in gt["cables"]]


def _sample(image: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Grey value (mean of RGB) at the nearest pixel of every point."""
    xy = np.rint(pts).astype(int)
    return image[xy[:, 1], xy[:, 0]].mean(axis=1)


def _away_from_plugs(gt: dict, path: np.ndarray) -> np.ndarray:
    """The path without the ends that the plugs cover."""
    cover = PLUG_LENGTH_CM * gt["px_per_cm"] + 2 * gt["cable_width_px"]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    return path[(s > cover) & (s < s[-1] - cover)]


def _far_from_everything(gt: dict, distance: float) -> np.ndarray:
    """Mask of pixels farther than ``distance`` px from every cable and hub."""
    h, w = gt["height"], gt["width"]
    things = np.zeros((h, w), dtype=np.uint8)
    for p in _paths(gt):
        cv2.polylines(things, [np.rint(p).astype(np.int32)], False, 255, 1)
    for x0, y0, x1, y1 in gt["hubs"]:
        cv2.rectangle(things, (x0, y0), (x1, y1), 255, -1)
    dist = cv2.distanceTransform(255 - things, cv2.DIST_L2, 5)
    return dist > distance


# ------------------------------------------------------------------ determinism


def test_same_seed_gives_identical_image_and_ground_truth() -> None:
    a = render_scene(tier_spec(1), seed=3)
    b = render_scene(tier_spec(1), seed=3)
    assert np.array_equal(a.image, b.image)
    assert a.ground_truth == b.ground_truth


def test_different_seeds_give_different_scenes() -> None:
    a = render_scene(tier_spec(1), seed=3)
    b = render_scene(tier_spec(1), seed=4)
    assert not np.array_equal(a.image, b.image)
    assert _paths(a.ground_truth)[0].shape != _paths(b.ground_truth)[0].shape or not np.allclose(
        _paths(a.ground_truth)[0], _paths(b.ground_truth)[0]
    )


# ------------------------------------------------------------------ ground truth format


def test_ground_truth_follows_the_contract(tier2: RenderedScene) -> None:
    gt = tier2.ground_truth
    assert gt.keys() >= GT_KEYS
    assert json.loads(json.dumps(gt)) == gt  # plain JSON types only
    assert (gt["width"], gt["height"]) == (1920, 1080)
    assert tier2.image.shape == (1080, 1920, 3) and tier2.image.dtype == np.uint8
    assert gt["px_per_cm"] == pytest.approx(22.6, abs=0.1)
    assert gt["cable_width_px"] == pytest.approx(9.0)
    assert gt["tier"] == 2 and gt["seed"] == 11
    assert gt["objects"] == []
    assert len(gt["hubs"]) == 2
    assert all(len(h) == 4 and all(isinstance(v, int) for v in h) for h in gt["hubs"])
    assert [c["id"] for c in gt["cables"]] == [0, 1]
    assert isinstance(gt["crossings"], int) and isinstance(gt["tangential_crossings"], int)
    assert gt["crossings"] == len(gt["crossing_points"])
    assert gt["tangential_crossings"] == sum(c["tangential"] for c in gt["crossing_points"])
    for cp in gt["crossing_points"]:
        assert set(cp) == {"xy", "angle_deg", "cables", "tangential"}
        assert 0.0 <= cp["angle_deg"] <= 90.0
        assert cp["cables"][0] <= cp["cables"][1] < len(gt["cables"])


def test_paths_are_dense_ordered_and_measured(tier2: RenderedScene) -> None:
    for cable in tier2.ground_truth["cables"]:
        path = np.asarray(cable["path"])
        steps = np.hypot(*np.diff(path, axis=0).T)
        assert steps.max() <= 2.0
        assert steps.min() > 0.0
        assert cable["path"][0] == cable["connectors"][0]
        assert cable["path"][-1] == cable["connectors"][1]
        assert cable["length_px"] == pytest.approx(steps.sum(), abs=1e-6)


def test_crossings_in_ground_truth_can_be_recounted(tier2: RenderedScene) -> None:
    gt = tier2.ground_truth
    n, n_tan, points = count_crossings(_paths(gt), cable_width_px=gt["cable_width_px"])
    assert (n, n_tan) == (gt["crossings"], gt["tangential_crossings"])
    assert points == gt["crossing_points"]


# ------------------------------------------------------------------ scene geometry


@pytest.mark.parametrize(("tier", "seed"), [(1, 0), (2, 1), (3, 2), (4, 3)])
def test_cables_stay_in_the_image_and_off_the_hubs(tier: int, seed: int) -> None:
    gt = render_scene(tier_spec(tier), seed).ground_truth
    assert len(gt["cables"]) == tier_spec(tier).n_cables
    for path in _paths(gt):
        assert path.min() >= 0
        assert path[:, 0].max() <= gt["width"] - 1 and path[:, 1].max() <= gt["height"] - 1
        for x0, y0, x1, y1 in gt["hubs"]:
            inside = (path[:, 0] >= x0) & (path[:, 0] <= x1)
            inside &= (path[:, 1] >= y0) & (path[:, 1] <= y1)
            assert not inside.any()


def test_connectors_sit_on_the_inner_hub_edges(light_scene: RenderedScene) -> None:
    gt = light_scene.ground_truth
    w = gt["cable_width_px"]
    left, right = sorted(gt["hubs"])
    starts = np.array([c["connectors"][0] for c in gt["cables"]])
    ends = np.array([c["connectors"][1] for c in gt["cables"]])
    for pts, hub, x_edge in ((starts, left, left[2]), (ends, right, right[0])):
        assert np.all(np.abs(pts[:, 0] - x_edge) <= 2.0)
        assert np.all((pts[:, 1] > hub[1]) & (pts[:, 1] < hub[3]))
        assert np.diff(np.sort(pts[:, 1])).min() > 3 * w
    # Hubs are 5 x 8 cm, the long side vertical.
    for x0, y0, x1, y1 in gt["hubs"]:
        assert (x1 - x0) / gt["px_per_cm"] == pytest.approx(5.0, abs=0.2)
        assert (y1 - y0) / gt["px_per_cm"] == pytest.approx(8.0, abs=0.2)


def test_cables_leave_their_hubs_perpendicularly(light_scene: RenderedScene) -> None:
    gt = light_scene.ground_truth
    reach = PLUG_LENGTH_CM * gt["px_per_cm"]
    for path in _paths(gt):
        for end, direction in ((path, 1.0), (path[::-1], -1.0)):
            near = end[np.hypot(*(end - end[0]).T) <= reach]
            d = near[-1] - near[0]
            assert d[0] * direction > 0
            assert abs(d[1]) <= 0.15 * abs(d[0])


def test_cables_are_long_and_bend_no_tighter_than_two_widths() -> None:
    for seed in (0, 1):
        gt = render_scene(tier_spec(4), seed).ground_truth
        w, nominal = gt["cable_width_px"], CABLE_LENGTH_CM * gt["px_per_cm"]
        for cable in gt["cables"]:
            assert 0.6 * nominal <= cable["length_px"] <= 1.05 * nominal
            path = np.asarray(cable["path"])
            d = np.diff(path, axis=0)
            heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
            seg = np.hypot(d[:, 0], d[:, 1])
            k = 6  # turning over ~6 steps (~11 px) against the arc length they span
            turn = np.abs(heading[k:] - heading[:-k])
            span = np.convolve(seg, np.ones(k), "valid")[1:]
            assert np.min(span / np.maximum(turn, 1e-9)) >= 2.0 * w


# ------------------------------------------------------------------ pixels


def test_light_cables_are_bright_on_a_dark_table(light_scene: RenderedScene) -> None:
    gt, image = light_scene.ground_truth, light_scene.image
    mid = (TABLE + CABLE) / 2
    for path in _paths(gt):
        values = _sample(image, _away_from_plugs(gt, path))
        assert np.mean(values > mid) >= 0.97
    far = _far_from_everything(gt, 6 * gt["cable_width_px"])
    table = image[far].mean(axis=1)
    assert np.mean(np.abs(table - TABLE) < 20) >= 0.99
    # Hubs are darker than the table.
    x0, y0, x1, y1 = gt["hubs"][0]
    assert image[y0 + 5 : y1 - 5, x0 + 5 : x1 - 5].mean() < TABLE - 10


def test_dark_cables_are_dark_on_a_light_table(dark_scene: RenderedScene) -> None:
    gt, image = dark_scene.ground_truth, dark_scene.image
    for path in _paths(gt):
        values = _sample(image, _away_from_plugs(gt, path))
        assert np.mean(values < 120) >= 0.97
    far = _far_from_everything(gt, 6 * gt["cable_width_px"])
    table = image[far].mean(axis=1)
    assert np.mean(np.abs(table - 200) < 40) >= 0.99
    x0, y0, x1, y1 = gt["hubs"][0]
    assert image[y0 + 5 : y1 - 5, x0 + 5 : x1 - 5].mean() < 40  # hubs stay near black


def test_later_cables_are_drawn_on_top() -> None:
    w = 9.0
    horizontal = np.array([[100.0, 200.0], [500.0, 200.0]])
    vertical = np.array([[300.0, 50.0], [300.0, 350.0]])
    spec = SceneSpec(width=600, height=400, table_level=40, cable_level=220, shadow=False)
    image = render_paths([horizontal, vertical], spec, seed=1).image.mean(axis=2)
    # On top, the vertical cable is continuous through the crossing; the horizontal one under
    # it is cut by the top cable's dark rim just beside the vertical one.
    assert image[200, 300] > 180
    rim_x = int(300 + w / 2 + 1)
    assert image[200, rim_x] < image[200, 320] - 30
    assert image[200 - round(w / 2) - 1, 300] > 180


def _crossing_profiles(rim: float, shading: float) -> tuple[np.ndarray, float]:
    """A vertical cable over a horizontal one: grey levels across the top cable (row 100), and
    how much darker the bottom cable is just beside the top one's edge than farther along."""
    horizontal = np.array([[100.0, 200.0], [500.0, 200.0]])
    vertical = np.array([[300.0, 50.0], [300.0, 350.0]])
    spec = SceneSpec(
        width=600,
        height=400,
        table_level=40,
        cable_level=220,
        shadow=False,
        noise_sigma=0.0,
        rim_strength=rim,
        shading=shading,
    )
    image = render_paths([horizontal, vertical], spec, seed=1).image.mean(axis=2)
    return image[100, 290:311], float(image[200, 320] - image[200, int(300 + 9.0 / 2 + 1)])


def test_rim_strength_sets_the_edge_line_that_shows_which_cable_is_on_top() -> None:
    # Just beside the top cable, the bottom one is cut by the top one's rim, less so with a
    # weaker rim; without one, only the top cable's own edge darkens it there.
    depth = [_crossing_profiles(r, 1.0)[1] for r in (0.0, 0.3, 0.6, 1.0)]
    assert depth == sorted(depth)
    assert depth[-1] - depth[0] > 10
    assert depth[1] - depth[0] > 2


def test_shading_zero_draws_flat_cables() -> None:
    across_shaded, _ = _crossing_profiles(1.0, 1.0)
    across_flat, _ = _crossing_profiles(1.0, 0.0)
    core = slice(7, 14)  # the middle 7 px of the 9 px cable
    assert np.ptp(across_shaded[core]) > 4
    assert np.ptp(across_flat[core]) < 1.5
    with pytest.raises(SceneError, match="rim_strength"):
        SceneSpec(rim_strength=1.5)
    with pytest.raises(SceneError, match="shading"):
        SceneSpec(shading=-0.1)


# ------------------------------------------------------------------ tiers


@pytest.mark.parametrize(("tier", "target"), [(1, 12), (2, 15), (3, 30), (4, 40)])
def test_tier_crossing_counts_are_near_their_targets(tier: int, target: int) -> None:
    spec = tier_spec(tier)
    assert spec.crossings_target == target and spec.tier == tier
    gts = [render_scene(spec, seed).ground_truth for seed in range(4)]
    mean = np.mean([g["crossings"] for g in gts])
    assert 0.75 * target <= mean <= 1.25 * target
    made = np.mean([g["tangential_made"] for g in gts])
    assert made >= spec.tangential_target - 0.5
    tangential = np.mean([g["tangential_crossings"] for g in gts])
    assert spec.tangential_target - 1 <= tangential <= spec.tangential_target + 2.5


def test_tier_specs_match_the_method() -> None:
    assert [tier_spec(t).n_cables for t in (1, 2, 3, 4)] == [2, 2, 3, 4]
    assert [tier_spec(t).crossings_target for t in (1, 2, 3, 4)] == [12, 15, 30, 40]
    assert tier_spec(1).cable_width_px == pytest.approx(9.0)
    assert tier_spec(1, 3840, 2160).cable_width_px == pytest.approx(18.0)
    assert tier_spec(2, noise_sigma=0.0).noise_sigma == 0.0


def test_bad_specs_raise_a_scene_error() -> None:
    with pytest.raises(SceneError):
        tier_spec(5)
    with pytest.raises(SceneError):
        tier_spec(1, no_such_field=1)
    with pytest.raises(SceneError, match="polarity"):
        SceneSpec(polarity="sideways")
    with pytest.raises(TraceError):
        SceneSpec(n_hubs=3)
    with pytest.raises(ValueError):
        SceneSpec(cable_width_px=0.0)
    with pytest.raises(SceneError, match="curve_style"):
        tier_spec(1, curve_style="curly")


def test_4k_scene_scales_with_the_image() -> None:
    scene = render_scene(tier_spec(1, 3840, 2160), seed=2)
    gt = scene.ground_truth
    assert scene.image.shape == (2160, 3840, 3)
    assert gt["px_per_cm"] == pytest.approx(45.2, abs=0.1)
    assert gt["cable_width_px"] == pytest.approx(18.0)
    nominal = CABLE_LENGTH_CM * gt["px_per_cm"]
    for cable in gt["cables"]:
        assert np.hypot(*np.diff(np.asarray(cable["path"]), axis=0).T).max() <= 2.0
        assert 0.6 * nominal <= cable["length_px"] <= 1.05 * nominal
    _, y0, _, y1 = gt["hubs"][0]
    assert (y1 - y0) == pytest.approx(8 * gt["px_per_cm"], abs=2)


# ------------------------------------------------------------------ count_crossings


@pytest.mark.parametrize("angle", [90.0, 60.0, 35.0])
def test_an_x_is_one_crossing_with_its_angle(angle: float) -> None:
    t = math.radians(angle)
    a = np.array([[0.0, 100.0], [200.0, 100.0]])
    b = np.array(
        [
            [100 - 80 * math.cos(t), 100 - 80 * math.sin(t)],
            [100 + 80 * math.cos(t), 100 + 80 * math.sin(t)],
        ]
    )
    n, n_tan, points = count_crossings([a, b], cable_width_px=9.0)
    assert (n, n_tan) == (1, 0)
    assert points[0]["xy"] == pytest.approx([100.0, 100.0], abs=0.01)
    assert points[0]["angle_deg"] == pytest.approx(angle, abs=0.1)
    assert points[0]["cables"] == [0, 1]


def test_a_shallow_crossing_is_tangential() -> None:
    t = math.radians(10.0)
    a = np.array([[0.0, 100.0], [300.0, 100.0]])
    b = np.array([[0.0, 100 - 150 * math.tan(t)], [300.0, 100 + 150 * math.tan(t)]])
    n, n_tan, points = count_crossings([a, b], cable_width_px=9.0)
    assert (n, n_tan) == (1, 1)
    assert points[0]["angle_deg"] == pytest.approx(10.0, abs=0.1)


def test_parallel_neighbours_are_a_tangential_crossing() -> None:
    a = np.array([[0.0, 50.0], [200.0, 50.0]])
    close = np.array([[20.0, 56.0], [180.0, 56.0]])
    far = np.array([[20.0, 80.0], [180.0, 80.0]])
    assert count_crossings([a, close], cable_width_px=9.0)[:2] == (1, 1)
    assert count_crossings([a, far], cable_width_px=9.0)[:2] == (0, 0)
    # Touching for less than 4 widths is no crossing.
    short = np.array([[20.0, 56.0], [50.0, 56.0]])
    assert count_crossings([a, short], cable_width_px=9.0)[:2] == (0, 0)


def test_a_cable_weaving_along_another_is_one_tangential_crossing() -> None:
    x = np.linspace(0, 400, 801)
    a = np.column_stack([x, np.full_like(x, 100.0)])
    b = np.column_stack([x, 100 + 3.0 * np.sin(x / 25.0)])  # crosses a ~5 times, within 3 px
    assert count_crossings([a, b], cable_width_px=9.0)[:2] == (1, 1)


def test_a_loop_is_a_self_crossing() -> None:
    # One arch of a prolate cycloid: a single loop, crossing itself at (200, ~134) at ~45 deg.
    th = np.linspace(-np.pi, np.pi, 600)
    x = 200 + 47.7 * th - 60 * np.sin(th)
    y = 160 - 60 * np.cos(th)
    n, n_tan, points = count_crossings([np.column_stack([x, y])], cable_width_px=9.0)
    assert (n, n_tan) == (1, 0)
    assert points[0]["cables"] == [0, 0]
    assert points[0]["xy"][0] == pytest.approx(200.0, abs=0.5)
    assert points[0]["angle_deg"] == pytest.approx(45.0, abs=2.0)


def test_count_crossings_rejects_malformed_paths() -> None:
    with pytest.raises(SceneError):
        count_crossings([np.zeros((5, 3))])
    with pytest.raises(SceneError):
        count_crossings([np.array([[0.0, 0.0], [np.nan, 1.0]])])


# ------------------------------------------------------------------ render_paths


def test_render_paths_without_hubs() -> None:
    a = np.array([[100.0, 100.0], [700.0, 400.0]])
    b = np.array([[100.0, 400.0], [400.0, 100.0], [650.0, 480.0]])  # crosses a twice
    spec = SceneSpec(width=800, height=500, table_level=60, cable_level=230)
    scene = render_paths([a, b], spec, seed=4)
    gt = scene.ground_truth
    assert scene.image.shape == (500, 800, 3)
    assert gt["hubs"] == [] and gt["seed"] == 4
    assert gt["crossings"] == 2 and gt["tangential_crossings"] == 0
    assert gt["cables"][1]["connectors"] == [[100.0, 400.0], [650.0, 480.0]]
    for path in _paths(gt):
        assert np.hypot(*np.diff(path, axis=0).T).max() <= 2.0
        assert np.mean(_sample(scene.image, path) > 145) >= 0.97
    assert scene.image[30:60, 350:450].mean() == pytest.approx(60, abs=15)


def test_render_paths_with_hubs_draws_hubs_and_plugs() -> None:
    hubs = [(20.0, 150.0, 80.0, 350.0), (720.0, 150.0, 780.0, 350.0)]
    a = np.array([[81.0, 220.0], [400.0, 120.0], [719.0, 280.0]])
    spec = SceneSpec(width=800, height=500, table_level=60, cable_level=230)
    with_hubs = render_paths([a], spec, seed=0, hubs=hubs)
    without = render_paths([a], spec, seed=0)
    assert with_hubs.ground_truth["hubs"] == [[20, 150, 80, 350], [720, 150, 780, 350]]
    hub_pixels = with_hubs.image[170:330, 30:70]
    assert hub_pixels.mean() < 40 < without.image[170:330, 30:70].mean()
    # The plug over the cable's first end is light grey, not cable-white, not table-dark.
    plug = with_hubs.image[218:223, 90:96].mean()
    assert 100 < plug < 215


def test_render_paths_rejects_bad_input() -> None:
    spec = SceneSpec(width=200, height=200)
    with pytest.raises(SceneError):
        render_paths([np.array([[1.0, 1.0]])], spec)
    with pytest.raises(SceneError):
        render_paths([np.array([[1.0, 1.0], [50.0, 50.0]])], spec, hubs=[(10, 10, 5, 50)])


# ------------------------------------------------------------------ wild curve style

WILD_SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def wild_gts() -> dict[int, list[dict]]:
    """Ground truths of wild scenes, by tier."""
    return {
        tier: [
            render_scene(tier_spec(tier, curve_style="wild"), seed).ground_truth
            for seed in WILD_SEEDS
        ]
        for tier in (1, 2, 3, 4)
    }


def _all_wild(wild_gts: dict[int, list[dict]]) -> list[dict]:
    return [gt for gts in wild_gts.values() for gt in gts]


def _radii(path: np.ndarray) -> np.ndarray:
    """Radius of curvature at every inner point: of the circle through it and its neighbours."""
    a, b, c = path[:-2], path[1:-1], path[2:]
    ab, bc, ca = (np.hypot(*(q - p).T) for p, q in ((a, b), (b, c), (c, a)))
    u, v = b - a, c - a
    twice_area = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    with np.errstate(divide="ignore"):
        return ab * bc * ca / (2 * twice_area)


def _tight_bends(path: np.ndarray, below: float) -> int:
    """How many separate stretches of the path bend with a radius under ``below`` px."""
    tight = np.concatenate([[0], (_radii(path) < below).astype(np.int8), [0]])
    return int(np.sum(np.diff(tight) == 1))


def test_wild_style_is_deterministic_and_unlike_the_smooth_one() -> None:
    spec = tier_spec(2, curve_style="wild")
    a, b = render_scene(spec, seed=3), render_scene(spec, seed=3)
    assert np.array_equal(a.image, b.image)
    assert a.ground_truth == b.ground_truth
    smooth = render_scene(tier_spec(2), seed=3)
    assert not np.array_equal(a.image, smooth.image)
    assert tier_spec(2).curve_style == "smooth" and spec.curve_style == "wild"


def test_wild_ground_truth_follows_the_contract(wild_gts: dict[int, list[dict]]) -> None:
    for tier, gts in wild_gts.items():
        for gt in gts:
            assert gt.keys() >= GT_KEYS
            assert json.loads(json.dumps(gt)) == gt
            assert gt["tier"] == tier and len(gt["cables"]) == tier_spec(tier).n_cables
            assert [c["id"] for c in gt["cables"]] == list(range(len(gt["cables"])))
            assert gt["crossings"] == len(gt["crossing_points"])
            for cable in gt["cables"]:
                path = np.asarray(cable["path"])
                steps = np.hypot(*np.diff(path, axis=0).T)
                assert steps.min() > 0.0 and steps.max() <= 2.0
                assert cable["connectors"] == [cable["path"][0], cable["path"][-1]]
                assert cable["length_px"] == pytest.approx(steps.sum(), abs=1e-6)
        gt = gts[0]
        n, n_tan, points = count_crossings(_paths(gt), cable_width_px=gt["cable_width_px"])
        assert (n, n_tan) == (gt["crossings"], gt["tangential_crossings"])
        assert points == gt["crossing_points"]


def test_wild_cables_bend_tightly_but_never_fold(wild_gts: dict[int, list[dict]]) -> None:
    gts = _all_wild(wild_gts)
    smallest, with_tight, tight_per_cable = [], 0, []
    for gt in gts:
        w = gt["cable_width_px"]
        radii = [_radii(p) / w for p in _paths(gt)]
        smallest.append(min(r.min() for r in radii))
        with_tight += any(r.min() < 1.5 for r in radii)
        tight_per_cable += [_tight_bends(p, 1.5 * w) for p in _paths(gt)]
    # Hairpins, teardrops and sharp S-bends: several per cable, the tightest about 0.6 widths.
    assert with_tight >= 0.8 * len(gts)
    assert np.mean(tight_per_cable) >= 2.0
    assert min(smallest) >= 0.5
    assert np.mean(smallest) < 1.0
    # A smooth cable has none of that.
    gt = render_scene(tier_spec(3), seed=0).ground_truth
    assert min(_radii(p).min() for p in _paths(gt)) > 2.0 * gt["cable_width_px"]


def test_wild_crossings_are_near_the_tier_targets(wild_gts: dict[int, list[dict]]) -> None:
    for tier, gts in wild_gts.items():
        spec = tier_spec(tier)
        target = spec.crossings_target
        assert 0.75 * target <= np.mean([g["crossings"] for g in gts]) <= 1.25 * target
        assert np.mean([g["tangential_made"] for g in gts]) >= spec.tangential_target - 0.5
        tangential = np.mean([g["tangential_crossings"] for g in gts])
        assert spec.tangential_target - 1 <= tangential <= spec.tangential_target + 3
    # Teardrops cross themselves at the neck.
    self_crossings = [
        sum(c["cables"][0] == c["cables"][1] for c in g["crossing_points"])
        for g in _all_wild(wild_gts)
    ]
    assert np.mean(self_crossings) >= 2


def test_wild_cables_stay_in_the_image_off_hubs_and_plugs(wild_gts: dict[int, list[dict]]) -> None:
    for gt in _all_wild(wild_gts):
        w, ppcm = gt["cable_width_px"], gt["px_per_cm"]
        plug_len, plug_w = PLUG_LENGTH_CM * ppcm, max(0.9 * ppcm, 1.6 * w)
        paths = _paths(gt)
        plugs = []  # (x0, x1, y, cable) of every plug's box
        for k, p in enumerate(paths):
            plugs.append((p[0, 0] - 0.2 * plug_len, p[0, 0] + 0.8 * plug_len, p[0, 1], k))
            plugs.append((p[-1, 0] - 0.8 * plug_len, p[-1, 0] + 0.2 * plug_len, p[-1, 1], k))
        for k, path in enumerate(paths):
            assert path.min() >= 0
            assert path[:, 0].max() <= gt["width"] - 1 and path[:, 1].max() <= gt["height"] - 1
            for x0, y0, x1, y1 in gt["hubs"]:
                inside = (path[:, 0] >= x0) & (path[:, 0] <= x1)
                inside &= (path[:, 1] >= y0) & (path[:, 1] <= y1)
                assert not inside.any()
            for x0, x1, y, owner in plugs:  # never hidden under another cable's plug
                if owner != k:
                    under = (path[:, 0] >= x0) & (path[:, 0] <= x1)
                    under &= np.abs(path[:, 1] - y) <= plug_w / 2
                    assert not under.any()


def test_wild_cables_leave_their_plugs_along_the_axis(wild_gts: dict[int, list[dict]]) -> None:
    for gt in _all_wild(wild_gts):
        w = gt["cable_width_px"]
        reach = 0.8 * PLUG_LENGTH_CM * gt["px_per_cm"] + 0.5 * w  # hidden part + half a width
        for path in _paths(gt):
            for end, direction in ((path, 1.0), (path[::-1], -1.0)):
                s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(end, axis=0).T))])
                lead = end[s <= reach]
                assert np.all(np.abs(lead[:, 1] - end[0, 1]) <= 0.05 * w)
                assert np.all(np.diff(lead[:, 0]) * direction > 0)


def test_wild_cables_are_as_long_as_smooth_ones(wild_gts: dict[int, list[dict]]) -> None:
    for gt in _all_wild(wild_gts):
        nominal = CABLE_LENGTH_CM * gt["px_per_cm"]
        for cable in gt["cables"]:
            assert 0.6 * nominal <= cable["length_px"] <= 1.05 * nominal


def test_wild_tips_meet_other_cables(wild_gts: dict[int, list[dict]]) -> None:
    """In scenes of 3-4 cables, hairpin or teardrop tips come within a width of others."""
    met = 0
    for gt in wild_gts[3] + wild_gts[4]:
        w, paths = gt["cable_width_px"], _paths(gt)
        for k, path in enumerate(paths):
            tips = path[1:-1][_radii(path) < 1.5 * w]
            others = [p for j, p in enumerate(paths) if j != k]
            if len(tips) and others:
                d = np.hypot(*(tips[:, None, :] - np.vstack(others)[None, :, :]).transpose(2, 0, 1))
                met += bool(d.min() < 1.3 * w)
    assert met >= len(wild_gts[3]) + len(wild_gts[4])


def test_wild_scene_at_another_size_scales_its_bends() -> None:
    gt = render_scene(tier_spec(1, 1280, 720, curve_style="wild"), seed=4).ground_truth
    w = gt["cable_width_px"]
    assert w == pytest.approx(6.0)
    for path in _paths(gt):
        assert np.hypot(*np.diff(path, axis=0).T).max() <= 2.0
        assert _radii(path).min() >= 0.5 * w
