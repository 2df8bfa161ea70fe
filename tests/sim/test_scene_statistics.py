"""``bench-scenes``: the crossings of the simulated scenes per tier, as their ground truth has
them."""

from __future__ import annotations

import pytest

from app.cli import main
from app.sim.scene_statistics import TierStatistics, scene_statistics, statistics_markdown

from .conftest import Scene


def test_the_counts_are_those_of_the_scenes_ground_truth(tier1: Scene) -> None:
    (row,) = scene_statistics([("1", 1, None)], [0])
    assert row.crossings == (tier1.gt["crossings"],)
    assert row.tangential == (tier1.gt["tangential_crossings"],)
    assert (row.n_cables, row.crossings_target, row.tangential_target) == (2, 12, 2)


def test_the_table_has_mean_spread_and_range_per_tier() -> None:
    rows = [TierStatistics("stress6", 6, (58, 62, 60), (5, 7, 6), 60, 6)]
    table = statistics_markdown(rows).splitlines()
    assert table[0].startswith("| tier | cables | scenes | crossings")
    assert table[2] == "| stress6 | 6 | 3 | 60.0 ± 1.6 (58-62) | 60 | 6.0 ± 0.8 (5-7) | 6 |"


def test_bad_requests_are_one_line_errors(capsys) -> None:
    with pytest.raises(SystemExit) as refused:  # the parser refuses it, before any scene
        main(["bench-scenes", "--seeds", "0"])
    assert refused.value.code == 2
    assert main(["bench-scenes", "--tiers", "5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "error: argument --seeds: must be 1 or more, got 0 (see run.py bench-scenes --help)",
        "error: unknown tier '5': tiers are 1, 2, 3, 4, stress6, stress8",
    ]
