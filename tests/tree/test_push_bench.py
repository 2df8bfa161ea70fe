"""The push bench's measures (side by side, a point still near, the summary) and one real push."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from app.tree.push_bench import (
    PushBenchError,
    PushRecord,
    marks_a_departure,
    nearest_two_cables,
    point_still_near,
    push_bench_markdown,
    run_push_bench,
    side_by_side_widths,
    summarise,
)
from tests.evaluation.truth_docs import truth_of_paths

W = 8.0  # cable width, px


def _two_cables_touching_for(length_px: float, gap_widths: float = 1.0):
    """Two horizontal cables ``gap_widths`` apart over x 400..400+length, 10 widths apart
    elsewhere (they bend away at both ends of the stretch)."""
    x0, x1 = 400.0, 400.0 + length_px
    a = np.array([[0, 300], [x0 - 100, 300], [x0, 300], [x1, 300], [x1 + 100, 300], [1600, 300]])
    near, far = 300 + gap_widths * W, 300 + 10 * W
    b = np.array([[0, far], [x0 - 100, far], [x0, near], [x1, near], [x1 + 100, far], [1600, far]])
    return truth_of_paths([a.astype(float), b.astype(float)], W, (1700, 600))


def _path_across(x: float, half_px: float = 30.0) -> np.ndarray:
    ys = np.arange(300 - half_px, 300 + half_px + 1, 1.0)
    return np.stack([np.full_like(ys, x), ys], axis=1)


def test_side_by_side_is_the_length_the_two_cables_touch_near_the_push():
    gt = _two_cables_touching_for(400.0)
    # A push across the middle of the stretch: within 10 widths (80 px) of it, the two lie
    # together over about 160 px = 20 widths.
    middle = side_by_side_widths(gt, (0, 1), _path_across(600.0))
    assert 17.0 <= middle <= 23.0
    # The two parted (3 widths apart): nothing side by side.
    parted = _two_cables_touching_for(400.0, gap_widths=3.0)
    assert side_by_side_widths(parted, (0, 1), _path_across(600.0)) == 0.0
    # A push far from the stretch sees none of it.
    assert side_by_side_widths(gt, (0, 1), _path_across(1500.0)) == 0.0
    # A shorter touching stretch measures shorter.
    short = _two_cables_touching_for(60.0)
    assert side_by_side_widths(short, (0, 1), _path_across(430.0)) < middle


def test_the_two_cables_nearest_a_point_are_found_in_order():
    gt = truth_of_paths(
        [
            np.array([[0, 100.0], [900, 100]]),
            np.array([[0, 300.0], [900, 300]]),
            np.array([[0, 140.0], [900, 140]]),
        ],
        W,
        (1000, 400),
    )
    assert nearest_two_cables(gt, (450, 110)) == (0, 2)
    one = truth_of_paths([np.array([[0, 100.0], [900, 100]])], W, (1000, 400))
    assert nearest_two_cables(one, (450, 110)) is None


def test_a_point_is_still_near_only_within_four_measured_widths_of_the_path():
    path = _path_across(600.0)
    point = SimpleNamespace(xy=(600.0 + 3.5 * W, 300.0))
    assert point_still_near(SimpleNamespace(divergence_points=[point], cable_width_px=W), path)
    point = SimpleNamespace(xy=(600.0 + 4.5 * W, 300.0))
    assert not point_still_near(SimpleNamespace(divergence_points=[point], cable_width_px=W), path)
    assert not point_still_near(SimpleNamespace(divergence_points=[], cable_width_px=W), path)


def test_a_pushed_point_marks_a_departure_only_within_three_widths_of_it():
    """Cable 0 (y = 300) and cable 1 (y = 380, 10 widths away) are traced; the trace from
    cable 0's start leaves it at x = 700 for cable 1. A point at that place marks the
    departure, one 4 widths on along cable 0 does not, nor one on the other cable's trace."""
    xs = np.arange(100.0, 1501.0, 2.0)
    zero = np.stack([xs, np.full_like(xs, 300.0)], axis=1)
    one = np.stack([xs, np.full_like(xs, 380.0)], axis=1)
    gt = truth_of_paths([zero, one], W, (1700, 600))
    wrong = np.concatenate([zero[xs <= 700.0], one[xs > 720.0]])
    points = [(700.0, 300.0), (700.0 + 4 * W, 300.0), (1200.0, 380.0)]
    result = SimpleNamespace(
        traces=[SimpleNamespace(path=wrong), SimpleNamespace(path=one.copy())],
        divergence_points=[SimpleNamespace(xy=xy) for xy in points],
    )
    assert [marks_a_departure(gt, result, k) for k in range(3)] == [True, False, False]


def _record(tier, before, after, planned=True, side=(10.0, 4.0), near=True, marks=False):
    return PushRecord(
        tier=tier,
        seed=1,
        point=0,
        xy=(1.0, 2.0),
        planned=planned,
        completed=planned,
        message="" if planned else "no IK",
        percent_before=before,
        percent_after=after if planned else None,
        side_by_side_before_widths=side[0],
        side_by_side_after_widths=side[1] if planned else None,
        point_still_near=near if planned else None,
        crossings_before=30,
        crossings_after=24 if planned else None,
        tangential_before=3,
        tangential_after=2 if planned else None,
        moved_mm=(20.0, 10.0, 2.0) if planned else None,
        wall_s=10.0,
        marks_departure=marks,
    )


def test_the_summary_counts_raised_and_lowered_and_leaves_out_unplanned_pushes():
    records = [
        _record("3", 80.0, 90.0, marks=True),
        _record("3", 80.0, 60.0, near=False),
        _record("3", 80.0, 80.5, side=(6.0, 6.0)),
        _record("3", 80.0, None, planned=False),
    ]
    (row,) = summarise(records, ["3"])
    assert (row["pushes"], row["planned"], row["completed"]) == (4, 3, 3)
    assert row["change_mean"] == pytest.approx((10.0 - 20.0 + 0.5) / 3)
    assert (row["raised"], row["lowered"]) == (1, 1)
    assert row["side_by_side_before"] == pytest.approx(26.0 / 3)
    assert row["side_by_side_after"] == pytest.approx(14.0 / 3)
    assert row["point_still_near"] == pytest.approx(2 / 3)
    assert row["moved_mm"] == [20.0, 10.0, 2.0]
    assert (row["crossings_before"], row["crossings_after"]) == (30.0, 24.0)
    assert (row["tangential_before"], row["tangential_after"]) == (3.0, 2.0)
    # one push at a point that marks a departure, two at false points (the unplanned one aside)
    assert (row["pushes_at_departure"], row["pushes_at_false_point"]) == (1, 2)
    assert row["change_at_departure"] == pytest.approx(10.0)
    assert row["change_at_false_point"] == pytest.approx((-20.0 + 0.5) / 2)
    table = push_bench_markdown(summarise(records, ["3", "4"]))
    lines = [
        line for line in table.splitlines() if line.startswith("| 3") or line.startswith("| 4")
    ]
    assert "3 / 4" in lines[0] and "1 / 1" in lines[0] and "67%" in lines[0]
    assert "30.0 (3.0) → 24.0 (2.0)" in lines[0]
    assert "10.0 (1) / -9.8 (2)" in lines[0]
    assert "0 / 0" in lines[1] and "–" in lines[1]  # a tier without pushes


def test_the_bench_refuses_no_pushes():
    with pytest.raises(PushBenchError, match="pushes"):
        run_push_bench(["3"], 1, 0, 0, config=None)  # type: ignore[arg-type]
    with pytest.raises(PushBenchError, match="output folder"):
        run_push_bench(["3"], 1, 1, 0, config=None, pictures=True)  # type: ignore[arg-type]


@pytest.mark.slow
def test_pushes_are_measured_from_the_same_start_and_the_same_seed_repeats_them(tmp_path):
    from app.tree.tree_config import load_trace_config

    config = load_trace_config()
    # Tier 3, seed 5: the closed-loop bench's scene 503015, whose first two points plan.
    records, rows = run_push_bench(["3"], 1, 2, 5, config, tmp_path, pictures=True)
    assert (tmp_path / "push_bench.json").is_file()
    assert sorted(p.name for p in tmp_path.glob("push_*.png")) == [
        f"push_503015_{r.point}.png" for r in records
    ]
    assert len(records) == 2 and rows[0]["planned"] == 2
    for r in records:
        assert r.completed and r.percent_after is not None and 0.0 <= r.percent_after <= 100.0
        assert r.moved_mm is not None and r.moved_mm[0] > 0.0  # the push moved cables near it
    again, _ = run_push_bench(["3"], 1, 2, 5, config, workers=2)  # in a worker process
    same = [{k: v for k, v in vars(r).items() if k != "wall_s"} for r in again]
    assert same == [{k: v for k, v in vars(r).items() if k != "wall_s"} for r in records]
