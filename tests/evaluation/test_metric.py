"""The §3 metric on hand-made scenes whose right answer is known, and on the foreign samples."""

from __future__ import annotations

import itertools
import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.evaluation.ground_truth import (
    SceneGroundTruth,
    load_ground_truth,
    load_predicted_paths,
)
from app.evaluation.metric import (
    followed_length,
    match_tolerance_px,
    resample_polyline,
    score_scene,
    start_radius_px,
)
from tests.evaluation.test_ground_truth import SAMPLE_FILES

WIDTH_PX = 9.0
PX_PER_CM = 22.6
TOL = max(WIDTH_PX, 5.0)  # 9
R_START = max(3 * WIDTH_PX, 1.5 * PX_PER_CM)  # 33.9


def polyline(*corners: tuple[float, float], step: float = 1.0) -> np.ndarray:
    """Densely sampled polyline through the corners."""
    pieces = []
    for a, b in itertools.pairwise(corners):
        n = max(1, math.ceil(math.dist(a, b) / step))
        t = np.linspace(0.0, 1.0, n + 1)[:-1, None]
        pieces.append(np.asarray(a) + t * (np.asarray(b) - np.asarray(a)))
    pieces.append(np.asarray([corners[-1]], dtype=float))
    return np.vstack(pieces)


def wavy(x0: float, x1: float, y0: float, amplitude: float = 80.0) -> np.ndarray:
    """A smooth curved cable, sampled every ~1 px."""
    x = np.arange(x0, x1 + 0.5, 0.5)
    y = y0 + amplitude * np.sin((x - x0) / 90.0)
    return np.column_stack((x, y))


def arc_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def scene_doc(*paths: np.ndarray) -> dict:
    """A §2 document holding the given true centrelines as cables 0, 1, ..."""
    cables = [
        {
            "id": i,
            "path": p.tolist(),
            "connectors": [p[0].tolist(), p[-1].tolist()],
            "length_px": arc_length(p),
        }
        for i, p in enumerate(paths)
    ]
    return {
        "width": 1920,
        "height": 1080,
        "px_per_cm": PX_PER_CM,
        "cable_width_px": WIDTH_PX,
        "cables": cables,
        "hubs": [],
        "crossings": 0,
        "tangential_crossings": 0,
        "tier": None,
        "seed": None,
    }


def scene(*paths: np.ndarray) -> SceneGroundTruth:
    """The typed scene holding the given true centrelines as cables 0, 1, ..."""
    return SceneGroundTruth.from_dict(scene_doc(*paths), source="test")


# Cable A runs right along y = 300 (1000 px); cable B runs down x = 600 (800 px), crossing A
# at A's midpoint (600, 300).
A = polyline((100, 300), (1100, 300))
B = polyline((600, 100), (600, 900))


# ---- constants and resampling ----------------------------------------------------------------


def test_radii_follow_the_contract() -> None:
    assert start_radius_px(9, 22.6) == pytest.approx(33.9)
    assert start_radius_px(15, 5.0) == pytest.approx(45.0)
    assert match_tolerance_px(9) == 9
    assert match_tolerance_px(2) == 5


def test_resample_keeps_ends_and_spacing() -> None:
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [10.0, 7.0]])  # repeated point
    out = resample_polyline(path, 2.0)
    np.testing.assert_allclose(out[0], [0, 0])
    np.testing.assert_allclose(out[-1], [10, 7])
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert len(out) == math.ceil(17 / 2) + 1
    assert steps.max() <= 2.0 + 1e-9
    assert steps.min() > 1.0  # uniform, bar the cut corner
    assert steps.sum() == pytest.approx(17.0, abs=0.5)


def test_resample_degenerate_inputs() -> None:
    assert resample_polyline(np.zeros((0, 2))).shape == (0, 2)
    np.testing.assert_allclose(resample_polyline(np.array([[3.0, 4.0]])), [[3.0, 4.0]])
    np.testing.assert_allclose(resample_polyline(np.array([[3.0, 4.0]] * 5)), [[3.0, 4.0]])
    np.testing.assert_allclose(
        resample_polyline(np.array([[0.0, 0.0], [1.0, 0.0]])), [[0, 0], [1, 0]]
    )
    with pytest.raises(ValueError):
        resample_polyline(np.zeros((4, 3)))
    with pytest.raises(ValueError):
        resample_polyline(np.array([[0.0, 0.0], [np.nan, 1.0]]))
    with pytest.raises(ValueError):
        resample_polyline(A, step_px=0.0)


# ---- followed length -------------------------------------------------------------------------


def test_followed_length_of_the_true_path_is_its_length() -> None:
    assert followed_length(A, A, WIDTH_PX, PX_PER_CM) == pytest.approx(1000.0, abs=0.5)


def test_followed_length_from_the_wrong_end_is_zero() -> None:
    assert followed_length(A, A[::-1], WIDTH_PX, PX_PER_CM) == 0.0


def test_followed_length_stops_where_the_path_leaves() -> None:
    q = polyline((100, 300), (400, 300), (400, 600))  # leaves A at x = 400, square corner
    assert followed_length(A, q, WIDTH_PX, PX_PER_CM) == pytest.approx(300.0, abs=4.0)


def test_window_does_not_jump_to_a_later_pass_of_the_same_cable() -> None:
    # C crosses itself at (450, 300): first at s = 350, again at s = 950.
    c = polyline((100, 300), (600, 300), (600, 150), (450, 150), (450, 450), (1000, 450))
    shortcut = polyline((100, 300), (450, 300), (450, 450), (1000, 450))
    assert arc_length(c) == pytest.approx(1650.0)
    assert followed_length(c, shortcut, WIDTH_PX, PX_PER_CM) == pytest.approx(350.0, abs=5.0)
    # The honest path through the loop gets it all.
    assert followed_length(c, c, WIDTH_PX, PX_PER_CM) == pytest.approx(1650.0, abs=1.0)


def test_brief_excursion_is_bridged_but_a_long_detour_is_not() -> None:
    # A spike whose tip is 11 px off the cable leaves tol for ~4 px (2 points): tolerated ...
    spike = polyline((100, 300), (500, 300), (501, 311), (502, 300), (1100, 300))
    assert followed_length(A, spike, WIDTH_PX, PX_PER_CM) == pytest.approx(1000.0, abs=1.0)
    # ... one whose tip is 16 px off leaves it for ~14 px (7 points), which ends the walk ...
    spike = polyline((100, 300), (500, 300), (501, 316), (502, 300), (1100, 300))
    assert followed_length(A, spike, WIDTH_PX, PX_PER_CM) == pytest.approx(400.0, abs=3.0)
    # ... and so does a 30 px detour: both stop where they left A, at s = 400.
    detour = polyline((100, 300), (500, 300), (500, 330), (540, 330), (540, 300), (1100, 300))
    assert followed_length(A, detour, WIDTH_PX, PX_PER_CM) == pytest.approx(400.0, abs=5.0)


def test_start_off_the_connector_gets_full_credit() -> None:
    q = np.vstack([polyline((100, 320), (130, 300)), polyline((130, 300), (1100, 300))[1:]])
    assert math.dist(q[0], A[0]) == pytest.approx(20.0)
    assert followed_length(A, q, WIDTH_PX, PX_PER_CM) == pytest.approx(1000.0, abs=0.5)
    s = score_scene(scene(A), [q])
    assert s.percent_correct == pytest.approx(100.0, abs=0.1)
    assert s.hallucinated == 0 and s.pairs_correct == 1


# ---- whole scenes ----------------------------------------------------------------------------


@pytest.mark.parametrize("reverse", [False, True], ids=["first-end", "second-end"])
def test_perfect_path_scores_100(reverse: bool) -> None:
    c = wavy(100, 1700, 500)
    s = score_scene(scene(c), [c[::-1] if reverse else c])
    assert s.percent_correct == pytest.approx(100.0, abs=1e-6)
    assert s.cables_fully_correct == 1 and s.pairs_correct == 1
    assert s.hallucinated == 0 and s.n_predicted == 1
    cable = s.cables[0]
    assert cable.length_px == pytest.approx(arc_length(c), rel=1e-3)
    followed = cable.followed_from_second_px if reverse else cable.followed_from_first_px
    other = cable.followed_from_first_px if reverse else cable.followed_from_second_px
    assert followed == pytest.approx(cable.length_px)
    assert other == 0.0


def test_jump_to_another_cable_at_the_midpoint() -> None:
    gt = scene(A, B)
    q = polyline((100, 300), (600, 300), (600, 900))  # A to the crossing, then down B
    s = score_scene(gt, [q])
    a, b = s.cables
    assert a.credit_px / a.length_px == pytest.approx(0.5, abs=0.01)
    assert b.credit_px == 0.0  # q does not start at an end of B
    assert s.percent_correct == pytest.approx(100 * 500 / 1800, abs=0.5)
    assert not a.fully_correct and not a.pair_correct
    assert s.hallucinated == 0


def test_jump_credits_the_cable_whose_end_it_starts_at() -> None:
    gt = scene(A, B)
    q = polyline((600, 100), (600, 300), (1100, 300))  # B to the crossing, then along A
    a, b = score_scene(gt, [q]).cables
    assert b.credit_px == pytest.approx(200.0, abs=3.0)
    assert a.credit_px == 0.0


def test_two_halves_from_both_ends_meet_in_the_middle() -> None:
    c = wavy(100, 1700, 500)
    n = len(c)
    first = c[: int(0.52 * n)]
    second = c[int(0.48 * n) :][::-1]
    s = score_scene(scene(c), [first, second])
    cable = s.cables[0]
    assert cable.followed_from_first_px / cable.length_px == pytest.approx(0.52, abs=0.01)
    assert cable.followed_from_second_px / cable.length_px == pytest.approx(0.52, abs=0.01)
    assert s.percent_correct == pytest.approx(100.0, abs=1e-6)
    assert cable.fully_correct and not cable.pair_correct
    assert s.cables_fully_correct == 1 and s.pairs_correct == 0


def test_credit_is_capped_at_the_cable_length() -> None:
    s = score_scene(scene(A), [A, A[::-1], A])
    cable = s.cables[0]
    assert cable.followed_from_first_px == pytest.approx(1000.0, abs=0.5)
    assert cable.followed_from_second_px == pytest.approx(1000.0, abs=0.5)
    assert cable.credit_px == pytest.approx(cable.length_px)
    assert s.percent_correct == pytest.approx(100.0)


def test_path_that_starts_nowhere_is_hallucinated_and_earns_nothing() -> None:
    gt = scene(A, B)
    midway = polyline((600, 300), (1100, 300))  # follows A, but from its middle
    stray = polyline((800, 700), (1000, 800))
    s = score_scene(gt, [midway, stray])
    assert s.hallucinated == 2 and s.n_predicted == 2
    assert s.percent_correct == 0.0
    assert all(c.credit_px == 0.0 for c in s.cables)


def test_best_path_per_end_counts_and_others_do_not_hurt() -> None:
    gt = scene(A, B)
    good = A.copy()
    bad = polyline((100, 300), (250, 300), (250, 600))  # also starts at A's first end
    stray = polyline((800, 700), (1000, 800))
    s = score_scene(gt, [bad, good, stray])
    assert s.cables[0].credit_px == pytest.approx(1000.0, abs=0.5)
    assert s.hallucinated == 1


@pytest.mark.parametrize(("offset", "expected"), [(0.8 * TOL, 100.0), (1.5 * TOL, 0.0)])
def test_parallel_offset_inside_and_outside_tolerance(offset: float, expected: float) -> None:
    q = A + np.array([0.0, offset])
    assert math.dist(q[0], A[0]) < R_START  # it does start at A's end
    s = score_scene(scene(A), [q])
    assert s.hallucinated == 0
    assert s.percent_correct == pytest.approx(expected, abs=0.5)


def test_small_noise_still_scores_full() -> None:
    rng = np.random.default_rng(3)
    c = wavy(100, 1700, 500)
    q = c[::6] + rng.normal(0.0, 1.5, size=c[::6].shape)
    s = score_scene(scene(c), [q])
    assert s.percent_correct >= 99.0
    assert s.pairs_correct == 1


def test_heavy_noise_breaks_the_walk() -> None:
    rng = np.random.default_rng(4)
    c = wavy(100, 1700, 500)
    q = c[::6] + rng.normal(0.0, 12.0, size=c[::6].shape)
    assert score_scene(scene(c), [q]).percent_correct < 50.0


def test_pair_correct_only_when_the_path_ends_at_the_other_end() -> None:
    overshoot = np.vstack([A, polyline((1100, 300), (1100, 500))[1:]])
    s = score_scene(scene(A), [overshoot])
    assert s.cables[0].fully_correct and not s.cables[0].pair_correct
    stops_short = A[: int(0.95 * len(A))]
    s = score_scene(scene(A), [stops_short])
    assert not s.cables[0].fully_correct and not s.cables[0].pair_correct
    nearly = A[: int(0.99 * len(A))]  # follows 99 % and ends 10 px from the end
    s = score_scene(scene(A), [nearly])
    assert s.cables[0].fully_correct and s.cables[0].pair_correct


def test_short_paths_are_counted_but_earn_nothing() -> None:
    gt = scene(A)
    s = score_scene(gt, [np.array([[100.0, 300.0]]), np.array([[900.0, 900.0]]), np.zeros((0, 2))])
    assert s.n_predicted == 3
    assert s.hallucinated == 2  # the far point and the empty path
    assert s.percent_correct == 0.0


def test_scene_without_cables() -> None:
    empty = SceneGroundTruth.from_dict(scene_doc())
    s = score_scene(empty, [A])
    assert s.percent_correct == 100.0 and s.hallucinated == 1 and s.cables == ()


def test_bad_predicted_path_raises_value_error() -> None:
    with pytest.raises(ValueError, match=r"predicted\[1\]"):
        score_scene(scene(A), [A, np.zeros((5, 3))])


def test_to_dict_is_json_ready() -> None:
    d = score_scene(scene(A, B), [A, B[::-1]]).to_dict()
    round_trip = json.loads(json.dumps(d))
    assert round_trip["percent_correct"] == pytest.approx(100.0)
    assert round_trip["pairs_correct"] == 2 and round_trip["n_predicted"] == 2
    assert [c["cable_id"] for c in round_trip["cables"]] == [0, 1]
    assert set(round_trip["cables"][0]) == {
        "cable_id",
        "length_px",
        "followed_from_first_px",
        "followed_from_second_px",
        "credit_px",
        "fully_correct",
        "pair_correct",
    }


def test_traces_file_round_trip(tmp_path: Path) -> None:
    traces = {"cables": [{"id": 0, "path": A[::4].tolist()}, {"id": 1, "path": [[5.0, 5.0]]}]}
    path = tmp_path / "traces.json"
    path.write_text(json.dumps(traces), encoding="utf-8")
    s = score_scene(scene(A), load_predicted_paths(path))
    assert s.percent_correct == pytest.approx(100.0, abs=0.1)
    assert s.hallucinated == 1


# ---- foreign samples -------------------------------------------------------------------------


@pytest.mark.skipif(not SAMPLE_FILES, reason="foreign sample scenes not found")
@pytest.mark.parametrize("index", range(4))
def test_sample_truth_scores_100_against_itself(index: int) -> None:
    gt = load_ground_truth(SAMPLE_FILES[index])
    s = score_scene(gt, [c.path for c in gt.cables])
    assert s.percent_correct == pytest.approx(100.0, abs=1e-6)
    assert s.cables_fully_correct == s.pairs_correct == len(gt.cables)
    assert s.hallucinated == 0
    reversed_paths = score_scene(gt, [c.path[::-1] for c in gt.cables])
    assert reversed_paths.percent_correct == pytest.approx(100.0, abs=1e-6)
    assert reversed_paths.pairs_correct == len(gt.cables)


@pytest.mark.skipif(not SAMPLE_FILES, reason="foreign sample scenes not found")
def test_sample_jump_at_a_crossing_credits_the_prefix_only() -> None:
    """A path follows cable 0 to its crossing with cable 1 nearest its middle, then cable 1."""
    path = SAMPLE_FILES[0]
    gt = load_ground_truth(path)
    crossings = json.loads(path.read_text(encoding="utf-8"))["crossing_points"]
    a, b = gt.cables[0].path, gt.cables[1].path
    arc_a = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(a, axis=0), axis=1))))

    def nearest(p: np.ndarray, xy: list[float]) -> int:
        return int(np.argmin(np.linalg.norm(p - np.asarray(xy), axis=1)))

    between = [c for c in crossings if sorted(c["cables"]) == [0, 1]]
    middle = min(between, key=lambda c: abs(arc_a[nearest(a, c["xy"])] - arc_a[-1] / 2))
    i_a, i_b = nearest(a, middle["xy"]), nearest(b, middle["xy"])
    q = np.vstack([a[: i_a + 1], b[i_b:]])
    s = score_scene(gt, [q])
    assert s.cables[0].credit_px == pytest.approx(arc_a[i_a], abs=15.0)
    assert 0.2 < s.cables[0].credit_px / s.cables[0].length_px < 0.8
    assert s.cables[1].credit_px == 0.0
    assert s.hallucinated == 0 and s.pairs_correct == 0


# ---- speed and properties --------------------------------------------------------------------


def test_tier4_like_scene_scores_right_without_hanging() -> None:
    rng = np.random.default_rng(0)
    cables = [wavy(100, 2300, 200 + 200 * i, amplitude=120) for i in range(4)]  # ~3000 px each
    gt = scene(*cables)
    assert all(c.length_px > 2800 for c in gt.cables)
    predicted = [c + rng.normal(0, 1.0, c.shape) for c in cables]
    predicted += [c[::-1][: len(c) // 2] for c in cables]
    score_scene(gt, predicted)  # warm-up
    t0 = time.perf_counter()
    s = score_scene(gt, predicted)
    elapsed = time.perf_counter() - t0
    assert s.percent_correct == pytest.approx(100.0, abs=0.5)
    # A guard against a walk that goes quadratic, not a timing (it takes about 0.3 s; 0.5 s
    # failed once beside a closed-loop episode on this 2-core machine): speed is for benchmarks.
    assert elapsed < 5.0


point = st.tuples(st.floats(0, 1920), st.floats(0, 1080))


@settings(max_examples=60, deadline=None)
@given(
    paths=st.lists(st.lists(point, min_size=0, max_size=40), max_size=5),
    start_at_end=st.lists(st.booleans(), min_size=5, max_size=5),
)
def test_random_paths_score_within_bounds(
    paths: list[list[tuple[float, float]]], start_at_end: list[bool]
) -> None:
    gt = scene(A, B)
    arrays = []
    for pts, anchored in zip(paths, start_at_end, strict=False):
        arr = np.asarray(pts, dtype=float).reshape(-1, 2)
        if anchored and len(arr):
            arr = np.vstack([A[:200:10], arr])  # start on A, then wander
        arrays.append(arr)
    s = score_scene(gt, arrays)
    assert 0.0 <= s.percent_correct <= 100.0
    assert 0 <= s.hallucinated <= s.n_predicted == len(arrays)
    assert s.pairs_correct <= s.cables_fully_correct <= len(gt.cables)
    for cable in s.cables:
        assert 0.0 <= cable.credit_px <= cable.length_px
        assert cable.followed_from_first_px <= cable.length_px + 1e-9
        assert cable.followed_from_second_px <= cable.length_px + 1e-9
