"""The perception benchmark: it runs end to end, scores what it traced, and prints its table."""

from __future__ import annotations

import dataclasses
import json
import os

import pytest

from app.config import load_perception_config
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
        # Every trace ended one way; the traces that follow their cable and those that left it
        # (the departures) are apart, and together no more than all.
        ends = r["trace_ends"]
        assert all(0 <= right <= n for right, n in ends.values())
        assert sum(right for right, _ in ends.values()) + r["departures"] <= sum(
            n for _, n in ends.values()
        )
        # What any comparison of the traces could catch includes what the points caught.
        assert r["caught"] <= r["markable"] <= r["departures"]
        assert 0 <= r["partner_wrong"] <= r["departures"]
    assert "traces that follow their cable, by how they ended" in table
    assert "departures near two traces meeting or parting" in table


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


def test_no_generated_scenes_benches_the_samples_folder_alone(tmp_path):
    """``per_tier`` 0 scores only a folder of scenes with their ground truth (a user's own)."""
    from pathlib import Path

    samples = Path(__file__).resolve().parents[2] / "samples"
    table = run_perception_bench(tiers=[1, 2], per_tier=0, seed=0, samples_dir=str(samples))
    rows = [line for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    assert [r.split("|")[1].strip().split(":")[0] for r in rows[1:]] == ["samples"]
    assert rows[1].split("|")[2].strip() == "1"  # the one scene of the folder
    with pytest.raises(TraceError, match="nothing to benchmark"):
        run_perception_bench(tiers=[1], per_tier=0, seed=0)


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


def _noise_checked(tmp_path, copies: int) -> tuple[str, dict, float, float]:
    """A small noise-checked bench: its table's header, its one row (JSON), and the row's
    noisy percent correct and mean change per scene as printed."""
    table = run_perception_bench(
        tiers=[2],
        per_tier=2,
        seed=1,
        width=640,
        height=360,
        out_dir=tmp_path,
        noise_check_sigma=2.0,
        noise_copies=copies,
    )
    (row,) = json.loads((tmp_path / "bench_perception.json").read_text())["rows"]
    (line,) = [ln for ln in table.splitlines() if ln.startswith("| tier")]
    noisy, change = (float(c) for c in line.strip("|").split("|")[-2:])
    return table.splitlines()[0], row, noisy, change


def test_the_noise_check_traces_a_noisy_copy_of_every_scene(tmp_path):
    header, row, noisy, change = _noise_checked(tmp_path, copies=1)
    assert "percent correct, noisy copies" in header and "mean change per scene" in header
    assert len(row["noisy_percents"]) == 2
    assert all(0.0 <= p <= 100.0 for p in row["noisy_percents"])
    base = row["percents"]
    assert noisy == pytest.approx(sum(row["noisy_percents"]) / 2, abs=0.05)
    expected = sum(abs(a - b) for a, b in zip(row["noisy_percents"], base, strict=True)) / 2
    assert change == pytest.approx(expected, abs=0.05)
    with pytest.raises(TraceError, match="sigma"):
        run_perception_bench(tiers=[1], per_tier=1, seed=0, noise_check_sigma=0.0)
    # Several copies a scene: the first is the single copy above, the row their mean.
    _, row3, noisy, change = _noise_checked(tmp_path, copies=3)
    assert row3["percents"] == base and row3["noise_copies"] == 3
    copies = row3["noisy_percents"]
    assert len(copies) == 6 and [copies[0], copies[3]] == row["noisy_percents"]
    assert noisy == pytest.approx(sum(copies) / 6, abs=0.05)
    expected = sum(abs(p - base[i // 3]) for i, p in enumerate(copies)) / 6
    assert change == pytest.approx(expected, abs=0.05)
    with pytest.raises(TraceError, match="copy"):
        run_perception_bench(tiers=[1], per_tier=1, seed=0, noise_check_sigma=2.0, noise_copies=0)
    with pytest.raises(TraceError, match="sigma"):
        run_perception_bench(tiers=[1], per_tier=1, seed=0, noise_copies=2)


def test_bench_in_colour_names_the_colours_and_refuses_them_with_a_polarity():
    table = run_perception_bench(
        tiers=[1], per_tier=1, seed=2, width=640, height=360, colours=((200, 45, 40), (70, 130, 80))
    )
    (row,) = [line for line in table.splitlines() if line.startswith("| tier")]
    assert "cables 200,45,40 on 70,130,80" in row
    percent = float(row.split("|")[3].split()[0])
    assert percent > 20.0  # red cables on a green mat are found and traced (0 before)
    with pytest.raises(TraceError, match="colours are for the synthetic renderer"):
        run_perception_bench(
            tiers=[1],
            per_tier=1,
            seed=0,
            polarity="dark_on_light",
            colours=((200, 45, 40), (70, 130, 80)),
        )


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one CPU core")
def test_with_redraws_the_bench_traces_each_picture_s_draws_side_by_side(tmp_path):
    base = load_perception_config(None)
    percents = {}
    for workers in (1, 2):
        redraws = dataclasses.replace(base.redraws, copies=2, workers=workers)
        out = tmp_path / str(workers)
        table = run_perception_bench(
            tiers=[2],
            per_tier=2,
            seed=5,
            width=640,
            height=360,
            out_dir=out,
            cfg=dataclasses.replace(base, redraws=redraws),
        )
        data = json.loads((out / "bench_perception.json").read_text())
        percents[workers] = data["rows"][0]["percents"]
        expected = "each picture's draws in 2 processes" if workers == 2 else "one process"
        assert expected in table.splitlines()[-1]
    assert percents[1] == percents[2]  # the same answers either way
