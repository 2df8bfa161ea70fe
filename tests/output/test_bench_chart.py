"""The benchmark for people: the Markdown table and the bar chart."""

from __future__ import annotations

import cv2
import numpy as np

from app.output.bench_chart import (
    FINAL_BGR,
    INITIAL_BGR,
    bench_markdown,
    render_bench_chart,
    write_bench_chart,
)


def tier_row(initial, final, std, **extra):
    row = {
        "trials": 13,
        "initial_mean": initial,
        "final_mean": final,
        "final_std": std,
        "all_correct": 11,
        "primitives": {"declutter": 0.0, "dilation": 0.2, "push": 1.9},
        "crossings_mean": 12.3,
        "tangential_mean": 2.1,
        "perception_s_per_cable": 0.07,
        "episode_wall_s": 41.0,
        "failed_trials": 0,
    }
    row.update(extra)
    return row


def make_bench():
    return {
        "clutter": "foreground",
        "method": "one-way",
        "seed": 0,
        "per_tier": 13,
        "tiers": {
            "stress8": tier_row(30.0, 40.0, 10.0, trials=5),
            "10": tier_row(50.0, 75.0, 0.0),
            "2": tier_row(
                25.0, 100.0, 0.0, initial_std=4.25, failed_trials=2, best_step_mean=100.0
            ),
            "stress6": tier_row(35.0, 45.0, 5.0, trials=5),
            "1": tier_row(71.2, 98.4, 3.1),
        },
    }


def test_markdown_has_one_row_per_tier_numeric_tiers_first():
    text = bench_markdown(make_bench())
    assert "one-way" in text and "foreground" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line]
    header, body = rows[0], rows[1:]
    assert "initial %" in header and "final %" in header and "push" in header
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in body]
    assert [c[0] for c in cells] == ["1", "2", "10", "stress6", "stress8"]
    columns = [c.strip() for c in header.strip("|").split("|")]
    assert all(len(c) == len(columns) for c in cells)
    one = dict(zip(columns, cells[0], strict=True))
    assert one["trials"] == "13"
    assert one["initial %"] == "71.2"
    assert one["final %"] == "98.4 ± 3.1"
    assert one["best step %"] == "–"  # a bench.json from before the column, or without steps
    assert one["all correct"] == "11/13"
    assert (one["declutter"], one["dilation"], one["push"]) == ("0.0", "0.2", "1.9")
    assert (one["crossings"], one["tangential"]) == ("12.3", "2.1")
    assert one["perception s/cable"] == "0.07"
    assert one["wall s/episode"] == "41.0"
    assert one["failed"] == "0"
    two = dict(zip(columns, cells[1], strict=True))
    assert two["initial %"] == "25.0 ± 4.2" or two["initial %"] == "25.0 ± 4.3"
    assert two["final %"] == "100.0 ± 0.0"
    assert two["best step %"] == "100.0"
    assert two["failed"] == "2"
    assert dict(zip(columns, cells[4], strict=True))["trials"] == "5"


def _bars(img, colour):
    """Bounding boxes (x, top, bottom) of the bars in ``colour``, left to right: the solid
    blocks that stand on the chart's baseline (the legend's swatch does not)."""
    mask = np.all(img == np.array(colour, np.uint8), axis=2).astype(np.uint8)
    n, _, boxes, _ = cv2.connectedComponentsWithStats(mask)
    found = [(x, y, y + h, w) for x, y, w, h, _ in boxes[1:n]]
    baseline = max(b for _, _, b, _ in found)
    return sorted((x, top, bottom, w) for x, top, bottom, w in found if bottom == baseline)


def test_chart_bars_are_proportional_to_the_percentages(tmp_path):
    bench = {
        "clutter": "none",
        "method": "trace",
        "seed": 0,
        "per_tier": 4,
        "tiers": {"1": tier_row(25.0, 100.0, 0.0), "2": tier_row(50.0, 75.0, 0.0)},
    }
    img = render_bench_chart(bench)
    assert img.shape == (600, 1000, 3)
    initial = _bars(img, INITIAL_BGR)
    final = _bars(img, FINAL_BGR)
    assert len(initial) == 2 and len(final) == 2
    initial = [b[:3] for b in initial]
    final = [b[:3] for b in final]
    heights = {
        "i1": initial[0][2] - initial[0][1],
        "i2": initial[1][2] - initial[1][1],
        "f1": final[0][2] - final[0][1],
        "f2": final[1][2] - final[1][1],
    }
    full = heights["f1"]
    assert full > 300  # the 100 % bar uses most of the 600 px height
    for key, pct in (("i1", 25), ("i2", 50), ("f2", 75)):
        assert abs(heights[key] - full * pct / 100) <= 2, (key, heights)
    # Per tier, initial stands left of final, and tier 1 left of tier 2.
    assert initial[0][0] < final[0][0] < initial[1][0] < final[1][0]

    path = write_bench_chart(bench, tmp_path / "out" / "bench.png")
    assert path == tmp_path / "out" / "bench.png"
    assert np.array_equal(cv2.imread(str(path)), img)


def test_chart_draws_the_final_std_as_an_error_bar_and_survives_missing_values():
    bench = make_bench()
    bench["tiers"]["stress6"]["initial_mean"] = None
    img = render_bench_chart(bench)
    final = _bars(img, FINAL_BGR)
    assert len(final) == 5 and len(_bars(img, INITIAL_BGR)) == 4
    # stress8 (the last): 40 % ± 10 %: a dark error bar runs up the bar's middle from its
    # top for 10 % of the axis.
    x, top, bottom, width = final[-1]
    full = bottom - final[1][1]  # tier 2's final is 100 %
    centre = img[:, x + width // 2 - 1 : x + width // 2 + 2].min(axis=1).max(axis=1)
    stretch = centre[top - int(0.1 * full) + 2 : top]
    assert stretch.size > 10 and (stretch < 100).all()
    assert (centre[top - int(0.1 * full) - 4 : top - int(0.1 * full) - 2] > 200).all()
    empty = render_bench_chart({"method": "trace", "clutter": "none", "tiers": {}})
    assert empty.shape == (600, 1000, 3)
