"""The closed-loop commands: ``python run.py`` (an episode), ``tree`` and ``bench``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pydot
import pytest
import yaml

from app.cli import _with_default_command, build_parser, main
from app.episode_cli import choose_sim_scene, cmd_episode
from app.output.reach_outline import REACH_COLOUR

REPO_ROOT = Path(__file__).resolve().parent.parent


def _args(argv):
    parser = build_parser()
    return parser.parse_args(_with_default_command(parser, argv))


def test_no_arguments_runs_an_episode_on_the_default_tier3_cluttered_scene():
    args = _args([])
    assert args.func is cmd_episode and args.backend == "pybullet"
    choose_sim_scene(args)
    assert (args.tier, args.seed, args.clutter, args.gui) == (3, 0, "foreground", False)


def test_episode_options_work_without_naming_the_command():
    args = _args(["-v", "--tier", "2", "--seed", "5", "--clutter", "none", "--gui"])
    assert args.func is cmd_episode and args.verbose
    choose_sim_scene(args)
    assert (args.tier, args.seed, args.clutter, args.gui) == (2, 5, "none", True)
    assert _args(["trace", "x.png"]).command == "trace"


def test_the_real_cell_refuses_the_simulated_scenes_options(capsys):
    assert main(["--backend", "yumi", "--tier", "2", "--gui"]) == 2
    err = capsys.readouterr().err
    assert "--tier, --gui" in err and err.count("\n") == 1


def test_an_episode_runs_in_the_simulated_cell_and_writes_its_run_folder(tmp_path):
    tree = yaml.safe_load((REPO_ROOT / "robot_config" / "tree.yaml").read_text())
    tree["max_steps"] = 1
    tree_file = tmp_path / "tree.yaml"
    tree_file.write_text(yaml.safe_dump(tree))
    out = tmp_path / "run"
    proc = subprocess.run(
        [
            sys.executable,
            str(REPO_ROOT / "run.py"),
            "--tier",
            "1",
            "--clutter",
            "none",
            "--seed",
            "3",
            "--tree-config",
            str(tree_file),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=REPO_ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    assert "step 0:" in proc.stdout and "final percent correct" in proc.stdout
    assert "TRACE step" in proc.stdout  # the tree, printed with its statuses
    for name in (
        "step_00/image.png",
        "step_00/overlay.png",
        "step_00/traces.json",
        "episode.json",
        "metrics.json",
        "tree.dot",
        "tree.txt",
        "report.html",
    ):
        assert (out / name).is_file(), name
    # the overlay shows the edge of the arms' reach (the far edge and its cut corners)
    overlay = cv2.cvtColor(cv2.imread(str(out / "step_00" / "overlay.png")), cv2.COLOR_BGR2RGB)
    assert np.all(overlay == REACH_COLOUR, axis=2).sum() > 1000
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["ended"] in ("resolved", "explained", "t_max", "no_action")
    assert 0.0 <= metrics["initial_percent"] <= 100.0
    assert metrics["steps"] == len(json.loads((out / "episode.json").read_text())["steps"])
    assert metrics["steps"] <= 2  # T_max = 1: at most one primitive, then one last look
    assert sum(metrics["primitives"].values()) <= 1


def test_tree_prints_every_stage_and_renders_a_dot_file(tmp_path, capsys):
    target = tmp_path / "tree.dot"
    assert main(["tree", "--render", str(target)]) == 0
    text = capsys.readouterr().out
    for stage in (
        "Observe",
        "Bi-directional trace",
        "Terminate check",
        "Occlusion check",
        "Declutter",
        "Classify",
        "Cluster Dilation",
        "Divergence Push",
    ):
        assert stage in text
    graphs = pydot.graph_from_dot_data(target.read_text())
    assert graphs and len(graphs[0].get_nodes()) >= 13


def _exit_status(argv) -> int:
    """main's status, whether the parser refused the arguments (it exits) or the command did."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.mark.parametrize(
    "argv",
    [
        ["bench", "--tiers", "5"],
        ["bench", "--per-tier", "0"],
        ["bench", "--workers", "-3"],
        ["bench-perception", "--per-tier", "-2"],
        ["bench-scenes", "--seeds", "0"],
        ["bench-push", "--tiers", "7"],
        ["bench-push", "--scenes", "0"],
        ["bench-push", "--pushes", "0"],
        ["bench-push", "--workers", "0"],
        ["bench-push", "--tiers", "3", "--out", "/proc/no/such/folder"],
        ["bench-dilation", "--tiers", "7"],
        ["bench-dilation", "--scenes", "0"],
        ["bench-dilation", "--dilations", "0"],
        ["bench-dilation", "--workers", "0"],
        ["bench-dilation", "--tiers", "4", "--out", "/proc/no/such/folder"],
        ["tree", "--render", "/proc/no/such/tree.dot"],
    ],
)
def test_a_bad_request_is_refused_in_one_line(argv, capsys):
    assert _exit_status(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1


def test_bench_refuses_a_bad_config_file_before_any_trial(tmp_path, capsys):
    """A robot file whose URDF is not beside it: one error, and no trial run for nothing."""
    robot = tmp_path / "robot.yaml"
    robot.write_text((REPO_ROOT / "robot_config" / "robot.yaml").read_text())
    out = tmp_path / "bench"
    assert main(["bench", "--tiers", "1", "--robot-config", str(robot), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "urdf_file" in err and err.count("\n") == 1
    assert not out.exists()


def test_a_bench_whose_every_trial_failed_exits_non_zero(tmp_path, capsys, monkeypatch):
    import app.tree.sim_episode as sim_episode

    def broken(*args, **kwargs):
        raise RuntimeError("the physics server went away")

    # the trial imports it when it runs (one worker: in this process)
    monkeypatch.setattr(sim_episode, "run_sim_episode", broken)
    out = tmp_path / "bench"
    assert main(["bench", "--tiers", "1", "--per-tier", "2", "--out", str(out)]) == 1
    assert "error: all 2 trials failed" in capsys.readouterr().err
    trials = json.loads((out / "trials.json").read_text())
    assert all("the physics server went away" in t["message"] for t in trials)


@pytest.mark.parametrize(
    "command",
    [
        "episode",
        "bench",
        "bench-push",
        "bench-dilation",
        "scene",
        "bench-perception",
        "bench-scenes",
        "bench-sim",
    ],
)
@pytest.mark.parametrize("seed", ["-1", "two"])
def test_a_bad_seed_is_one_line_naming_the_option(command, seed, capsys):
    with pytest.raises(SystemExit) as exit_info:  # refused by the parser, before any work
        main([command, "--seed", seed])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: argument --seed: a seed is") and err.count("\n") == 1
