"""The episode benchmark's bookkeeping: its seeds, tiers and the CONTRACTS.md §4 table."""

from __future__ import annotations

import json

import pytest

from app.tree.episode_bench import BenchError, parse_tiers, summarise, trial_specs


def test_a_tiers_scenes_do_not_depend_on_which_other_tiers_run():
    alone = trial_specs(["3"], 2, "none", 7)
    together = trial_specs(["1", "3", "stress6"], 2, "none", 7)
    assert [s.seed for s in alone] == [s.seed for s in together if s.tier_key == "3"]
    seeds = [s.seed for s in together]
    assert len(set(seeds)) == len(seeds)
    stress = [s for s in together if s.tier_key == "stress6"]
    assert all(s.tier == 4 and s.n_cables == 6 for s in stress)


def test_unknown_tiers_and_empty_benches_are_refused():
    with pytest.raises(BenchError, match="unknown tier"):
        parse_tiers("1,5")
    with pytest.raises(BenchError):
        parse_tiers(" , ")
    with pytest.raises(BenchError, match="per-tier"):
        trial_specs(["1"], 0, "none", 0)


def _row(tier, initial, final, all_correct, push, failed=False, by_step=None):
    return {
        "percent_by_step": by_step if by_step is not None else [initial, final],
        "tier": tier,
        "seed": 0,
        "failed": failed,
        "initial": initial,
        "final": final,
        "all_correct": all_correct,
        "primitives": {"declutter": 0, "dilation": 0, "push": push},
        "crossings": 12,
        "tangential": 2,
        "perception_s_per_cable": 0.1,
        "wall_s": 30.0,
    }


def test_the_summary_has_the_contracts_fields_and_means():
    rows = [
        _row("1", 60.0, 100.0, True, 2),
        _row("1", 80.0, 90.0, False, 4),
        {"tier": "1", "seed": 1, "failed": True, "message": "boom", "wall_s": 1.0},
    ]
    table = summarise(rows, ["1"])["1"]
    assert table["trials"] == 3 and table["failed_trials"] == 1
    assert table["initial_mean"] == 70.0 and table["final_mean"] == 95.0
    assert table["final_std"] == 5.0 and table["all_correct"] == 1
    assert table["primitives"] == {"declutter": 0.0, "dilation": 0.0, "push": 3.0}
    for key in ("crossings_mean", "tangential_mean", "perception_s_per_cable", "episode_wall_s"):
        assert table[key] is not None


def test_the_summary_keeps_each_trials_best_step_beside_its_final():
    rows = [
        _row("3", 80.0, 50.0, False, 3, by_step=[80.0, 100.0, 70.0, 50.0]),
        _row("3", 60.0, 70.0, False, 2, by_step=[60.0, 65.0, 70.0]),
        _row("3", 90.0, 90.0, False, 0, by_step=[]),  # no steps recorded: left out
    ]
    table = summarise(rows, ["3"])["3"]
    assert table["best_step_mean"] == 85.0
    assert table["final_mean"] == 70.0


def test_each_finished_trial_is_on_disk_before_the_next_one_runs(tmp_path, monkeypatch):
    import app.tree.episode_bench as bench_module

    seen_on_disk: list[int] = []

    def fake_trial(spec) -> dict:
        trials = tmp_path / "trials.json"
        seen_on_disk.append(len(json.loads(trials.read_text())) if trials.exists() else 0)
        return _row(spec.tier, 50.0, 60.0, False, 1)

    monkeypatch.setattr(bench_module, "run_trial", fake_trial)
    monkeypatch.setattr(bench_module, "write_bench_chart", lambda bench, path: None)
    bench_module.run_episode_bench(["1"], 3, "none", 0, 1, tmp_path)
    assert seen_on_disk == [0, 1, 2]
    assert len(json.loads((tmp_path / "trials.json").read_text())) == 3


def test_a_trial_records_its_episode_step_by_step(monkeypatch):
    """trials.json has, per step, the percent correct, the resolved pairs, those of them that
    join the two ends of one true cable, and the primitive that followed (None at the last
    image); a trial that ended resolved on a wrong pair says so."""
    from types import SimpleNamespace

    import app.tree.sim_episode as sim_episode
    from app.perception.types import Connector, StopReason
    from app.tree.episode import EpisodeResult, StepRecord
    from app.tree.episode_bench import run_trial
    from app.tree.episode_state import EndReason, EpisodeEnd, Primitive, Refusal

    # Two straight true cables: connectors 0 -> 1 (y = 100) and 2 -> 3 (y = 300).
    ends = {0: [100.0, 100.0], 1: [900.0, 100.0], 2: [100.0, 300.0], 3: [900.0, 300.0]}
    truth = {
        "width": 1000,
        "height": 400,
        "px_per_cm": 10.0,
        "cable_width_px": 6.0,
        "cables": [
            {
                "id": k,
                "path": [ends[a], ends[b]],
                "connectors": [ends[a], ends[b]],
                "length_px": 800.0,
            }
            for k, (a, b) in enumerate(((0, 1), (2, 3)))
        ],
        "hubs": [],
        "crossings": 12,
        "tangential_crossings": 2,
    }
    connectors = [Connector(k, tuple(xy), None, None, 1.0) for k, xy in ends.items()]

    def step(index, percent, pairs, primitive, untraced=0.0, points=0, wall=1.0):
        cables = [SimpleNamespace(resolved=True, connectors=p) for p in pairs]
        cables.append(SimpleNamespace(resolved=False, connectors=(2, None)))
        stops = [StopReason.CONNECTOR] * 3 + [StopReason.LOST]
        trace_ends = [(3, 0), (0, 1), (1, 0), (2, None)]
        result = SimpleNamespace(
            cables=cables,
            connectors=connectors,
            timing_s={"total": 0.4},
            untraced=SimpleNamespace(share=untraced),
            divergence_points=[None] * points,
            paired_connectors={c for p in pairs for c in p},
            traces=[
                SimpleNamespace(stop=s, start_connector=a, end_connector=b)
                for s, (a, b) in zip(stops, trace_ends, strict=True)
            ],
            objects=[SimpleNamespace(hides_any_cable=index == 0)],
        )
        refusals = (Refusal(Primitive.PUSH, (5.0, 5.0), "no plan in the image: " + "x" * 300),)
        action = (
            SimpleNamespace(primitive=primitive, arm="left", refusals=())
            if primitive
            else SimpleNamespace(primitive=None, arm=None, refusals=refusals)
        )
        score = SimpleNamespace(percent_correct=percent, cables_fully_correct=0, cables=[1, 2])
        return StepRecord(index, None, result, score, action, "", wall)

    steps = [
        step(0, 60.0, [(0, 1)], Primitive.PUSH, untraced=0.08, points=2, wall=0.4),
        step(1, 75.5, [(0, 1), (2, 3)], Primitive.DILATION, untraced=0.01, points=1, wall=2.25),
        step(2, 70.0, [(0, 3)], None, wall=1.5),
    ]
    scene = {"cables": 2, "crossings": 12, "tangential_crossings": 2}

    def run(end):
        episode = EpisodeResult(steps, EpisodeEnd(end, "the end"), 3.0, 9.0)
        monkeypatch.setattr(
            sim_episode,
            "run_sim_episode",
            lambda *a, **k: SimpleNamespace(result=episode, scene=scene, truth=truth),
        )
        return run_trial(trial_specs(["1"], 1, "none", 0)[0])

    row = run(EndReason.NO_ACTION)
    assert row["percent_by_step"] == [60.0, 75.5, 70.0]
    assert row["resolved_pairs_by_step"] == [1, 2, 1]
    assert row["resolved_pairs_right_by_step"] == [1, 2, 0]
    assert row["primitive_by_step"] == ["push", "dilation", None]
    # what perception alone said of each step
    assert row["untraced_share_by_step"] == [0.08, 0.01, 0.0]
    assert row["points_by_step"] == [2, 1, 0]
    assert row["paired_share_by_step"] == [0.5, 1.0, 0.5]
    assert row["connector_end_share_by_step"] == [0.75, 0.75, 0.75]
    assert row["wall_s_by_step"] == [0.4, 2.25, 1.5]
    assert row["trace_ends_by_step"][0] == [[0, 1], [1, 0], [2, None], [3, 0]]
    assert row["hiding_objects_by_step"] == [1, 0, 0]
    assert row["refusals_by_step"][:2] == [[], []]
    ((what, why),) = row["refusals_by_step"][2]
    assert what == "push" and why.startswith("no plan in the image: x") and len(why) == 200
    assert row["initial"] == 60.0 and row["final"] == 70.0 and row["ended"] == "no_action"
    assert row["ended_resolved_wrong"] is False
    json.dumps(row)
    row = run(EndReason.RESOLVED)
    assert row["ended_resolved_wrong"] is True
    table = summarise([row, _row("1", 50.0, 60.0, False, 1)], ["1"])["1"]
    assert (table["resolved_ends"], table["resolved_ends_wrong"]) == (1, 1)
    assert table["explained_ends"] == 0
    row = run(EndReason.EXPLAINED)
    assert row["ended"] == "explained" and row["ended_resolved_wrong"] is False
    assert summarise([row], ["1"])["1"]["explained_ends"] == 1
