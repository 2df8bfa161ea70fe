"""The perception benchmark: it runs end to end, scores what it traced, and prints its table."""

from __future__ import annotations

import json

import pytest

from app.errors import TraceError
from app.evaluation.perception_bench import run_perception_bench


def test_bench_prints_one_row_per_tier_and_writes_json(tmp_path):
    table = run_perception_bench(
        tiers=[1, 4], per_tier=1, seed=3, width=640, height=360, out_dir=tmp_path
    )
    rows = [line for line in table.splitlines() if line.startswith("| tier")]
    assert len(rows) == 2
    data = json.loads((tmp_path / "bench_perception.json").read_text())
    assert [len(r["percents"]) for r in data["rows"]] == [1, 1]
    for r in data["rows"]:
        assert 0.0 <= r["percents"][0] <= 100.0
        assert r["stage_s_per_cable"]["total"][0] > 0.0
        # Every departure falls in one crossing-angle bin, every caught one too.
        assert sum(r["departure_angle_counts"]) == r["departures"]
        assert sum(r["caught_angle_counts"]) == r["caught"]
        pairs = zip(r["caught_angle_counts"], r["departure_angle_counts"], strict=True)
        assert all(c <= n for c, n in pairs)


def test_bench_wild_style_and_a_missing_samples_folder(tmp_path):
    table = run_perception_bench(
        tiers=[2], per_tier=1, seed=0, width=640, height=360, curve_style="wild"
    )
    assert "wild" in table
    with pytest.raises(TraceError, match="no such folder"):
        run_perception_bench(
            tiers=[1],
            per_tier=1,
            seed=0,
            width=640,
            height=360,
            samples_dir=str(tmp_path / "nowhere"),
        )


def test_bench_on_a_simulated_cell_scene():
    table = run_perception_bench(tiers=[1], per_tier=1, seed=5, renderer="sim")
    (row,) = [line for line in table.splitlines() if line.startswith("| tier")]
    assert "simulated cell, clutter none" in row
    percent = float(row.split("|")[3].split("±")[0])
    assert 0.0 <= percent <= 100.0
    with pytest.raises(TraceError, match="clutter"):
        run_perception_bench(tiers=[1], per_tier=1, seed=0, clutter="foreground")
    with pytest.raises(TraceError, match="renderer"):
        run_perception_bench(tiers=[1], per_tier=1, seed=0, renderer="photo")
