"""The dilation bench's measures at p* (clearance, free share, cables within reach, a cluster
point still near), its summary and table, and one real dilation."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from app.perception.divergence import DivergenceKind
from app.tree.dilation_bench import (
    REACH_WIDTHS,
    DilationBenchError,
    DilationRecord,
    TrueCables,
    cluster_still_near,
    dilation_bench_markdown,
    reach_circle,
    run_dilation_bench,
    summarise,
)
from tests.evaluation.truth_docs import truth_of_paths

W = 8.0  # cable width, px


def _horizontal(y: float) -> np.ndarray:
    return np.array([[0.0, y], [900.0, y]])


def test_the_clearance_is_the_distance_to_the_nearest_cable_in_widths():
    gt = truth_of_paths([_horizontal(300.0), _horizontal(340.0)], W, (1000, 600))
    assert TrueCables(gt).clearance_widths((450.0, 310.0)) == pytest.approx(10.0 / W, abs=0.02)
    assert TrueCables(gt).clearance_widths((450.0, 320.0)) == pytest.approx(20.0 / W, abs=0.02)
    assert TrueCables(gt).clearance_widths((450.0, 100.0)) == pytest.approx(200.0 / W, abs=0.02)


def test_the_free_share_leaves_out_a_band_one_width_either_side_of_each_cable():
    gt = truth_of_paths([_horizontal(300.0)], W, (1000, 600))
    assert TrueCables(gt).free_share((450.0, 100.0), REACH_WIDTHS) == 1.0  # far from the cable
    # Through the centre of the disc: the band |y| <= w, 2w wide across a disc of radius 8w.
    r = REACH_WIDTHS
    band = 2.0 * (np.sqrt(r * r - 1.0) + r * r * np.arcsin(1.0 / r))  # in w^2
    expected = 1.0 - band / (np.pi * r * r)
    assert TrueCables(gt).free_share((450.0, 300.0), REACH_WIDTHS) == pytest.approx(
        expected, abs=0.02
    )
    # A second cable through the disc takes a second band.
    two = truth_of_paths([_horizontal(300.0), _horizontal(300.0 + 4 * W)], W, (1000, 600))
    assert TrueCables(two).free_share((450.0, 300.0), REACH_WIDTHS) < expected - 0.1


def test_the_cables_within_reach_are_those_that_pass_through_the_disc():
    gt = truth_of_paths(
        [_horizontal(300.0 + k * W) for k in (2.0, 6.0, 7.9, 10.0, -3.0)], W, (1000, 600)
    )
    assert TrueCables(gt).cables_within((450.0, 300.0), REACH_WIDTHS) == 4
    assert TrueCables(gt).cables_within((450.0, 300.0), 2.5) == 1


def test_the_reach_circle_is_the_rim_of_the_measured_disc():
    gt = truth_of_paths([_horizontal(300.0)], W, (1000, 600))
    rim = reach_circle((450.0, 200.0), gt)
    assert np.allclose(np.hypot(rim[:, 0] - 450.0, rim[:, 1] - 200.0), REACH_WIDTHS * W)
    assert np.allclose(rim[0], rim[-1])  # closed


def test_only_a_cluster_point_within_four_widths_is_still_near():
    def result(*points):
        return SimpleNamespace(
            cable_width_px=W,
            divergence_points=[SimpleNamespace(xy=xy, kind=kind) for xy, kind in points],
        )

    cluster, tangential = DivergenceKind.CLUSTER, DivergenceKind.TANGENTIAL
    assert cluster_still_near(result(((100.0 + 3.5 * W, 100.0), cluster)), (100.0, 100.0))
    assert not cluster_still_near(result(((100.0 + 4.5 * W, 100.0), cluster)), (100.0, 100.0))
    assert not cluster_still_near(result(((100.0, 100.0), tangential)), (100.0, 100.0))
    assert not cluster_still_near(result(), (100.0, 100.0))


def _record(seed, before, after, planned=True, clearance=(2.0, 5.0), near=False):
    return DilationRecord(
        tier="4",
        seed=seed,
        point=0,
        xy=(1.0, 2.0),
        planned=planned,
        completed=planned,
        message="" if planned else "no IK",
        percent_before=before,
        percent_after=after if planned else None,
        clearance_before_widths=clearance[0],
        clearance_after_widths=clearance[1] if planned else None,
        free_share_before=0.5,
        free_share_after=0.9 if planned else None,
        cables_within_before=3,
        cables_within_after=2 if planned else None,
        point_still_near=near if planned else None,
        crossings_before=40,
        crossings_after=42 if planned else None,
        moved_mm=(30.0, 10.0, 2.0) if planned else None,
        wall_s=20.0,
    )


def test_the_summary_counts_scenes_and_leaves_out_unplanned_dilations():
    records = [
        _record(1, 80.0, 90.0),
        _record(1, 80.0, 60.0, clearance=(4.0, 3.0), near=True),
        _record(2, 70.0, 70.5),
        _record(2, 70.0, None, planned=False, clearance=(9.0, 9.0)),
    ]
    (row,) = summarise(records, ["4"], 5)
    assert row["scenes"] == 5 and row["scenes_with_dilations"] == 2
    assert (row["dilations"], row["planned"], row["completed"]) == (4, 3, 3)
    assert row["change_mean"] == pytest.approx((10.0 - 20.0 + 0.5) / 3)
    assert (row["raised"], row["lowered"]) == (1, 1)
    assert row["clearance_before"] == pytest.approx(8.0 / 3)  # the unplanned one left out
    assert row["clearance_after"] == pytest.approx(13.0 / 3)
    assert (row["clearer"], row["less_clear"]) == (2, 1)
    assert row["point_still_near"] == pytest.approx(1 / 3)
    assert row["wall_s"] == pytest.approx(20.0)
    (empty,) = summarise([], ["3"], 2)
    lines = dilation_bench_markdown([row, empty]).splitlines()[2:]
    assert "5 (2)" in lines[0] and "3 / 4" in lines[0] and "33%" in lines[0]
    assert "2.7 → 4.3 (2 / 1)" in lines[0] and "0.50 → 0.90" in lines[0] and "3.0 → 2.0" in lines[0]
    assert "2 (0)" in lines[1] and "0 / 0" in lines[1] and "–" in lines[1]


def test_the_bench_refuses_no_dilations_and_pictures_without_a_folder():
    with pytest.raises(DilationBenchError, match="dilations"):
        run_dilation_bench(["4"], 1, 0, 0, config=None)  # type: ignore[arg-type]
    with pytest.raises(DilationBenchError, match="output folder"):
        run_dilation_bench(["4"], 1, 1, 0, config=None, pictures=True)  # type: ignore[arg-type]


@pytest.mark.slow
def test_a_dilation_in_a_generated_scene_spreads_its_cluster_and_repeats_in_a_worker(tmp_path):
    from app.tree.tree_config import load_trace_config

    config = load_trace_config()
    # Tier 4, seed 3: the closed-loop bench's scene 304009, whose fourth point is a cluster.
    records, rows = run_dilation_bench(["4"], 1, 1, 3, config, tmp_path, pictures=True)
    assert (tmp_path / "dilation_bench.json").is_file()
    assert [p.name for p in tmp_path.glob("dilation_*.png")] == [
        f"dilation_304009_{r.point}.png" for r in records
    ]
    assert len(records) == 1 and rows[0]["planned"] == 1
    (r,) = records
    assert r.completed and r.moved_mm is not None and r.moved_mm[0] > 0.0
    assert r.clearance_after_widths is not None and r.free_share_after is not None
    assert r.clearance_after_widths > r.clearance_before_widths + 1.0
    assert r.free_share_after > r.free_share_before
    again, _ = run_dilation_bench(["4"], 1, 1, 3, config, workers=2)  # in a worker process
    same = [{k: v for k, v in vars(x).items() if k != "wall_s"} for x in again]
    assert same == [{k: v for k, v in vars(x).items() if k != "wall_s"} for x in records]
