"""The closed-loop commands of ``run.py``: ``episode`` (the main job), ``tree`` and ``bench``."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from app.cli_types import count_arg, output_folder, seed_arg
from app.errors import TraceError

if TYPE_CHECKING:
    from app.tree.tree_config import TraceConfig

logger = logging.getLogger("trace")

REPO_ROOT = Path(__file__).resolve().parent.parent
CLUTTER = ("none", "foreground", "background")


def _config(args: argparse.Namespace):
    from dataclasses import replace

    from app.tree.tree_config import load_trace_config

    config = load_trace_config(args.config, args.robot_config, args.tree_config)
    return replace(config, method=getattr(args, "baseline", None) or "trace")


def _step_line(record) -> str:
    """One line per step: its score and the primitive it ran."""
    from skills.sequence import arm_phrase

    pct = "n/a" if record.percent is None else f"{record.percent:.1f}%"
    action = record.action
    if action is None or action.primitive is None:
        what = "no primitive"
    else:
        outcome = "done" if action.outcome and action.outcome.ok else "FAILED"
        where = f"({action.target_xy[0]:.0f}, {action.target_xy[1]:.0f})"
        what = f"{action.primitive.value} at {where} by {arm_phrase(action.arm)}: {outcome}"
        if action.outcome and not action.outcome.ok:
            what += f" ({action.outcome.message})"
        what += f"; {action.why}"
    refused = len(action.refusals) if action is not None else 0
    extra = f"; {refused} candidate(s) refused" if refused else ""
    return f"step {record.index}: {pct} correct; {what}{extra}"


def _show_tree(args: argparse.Namespace):
    def show(text: str) -> None:
        if not args.quiet_tree:
            sys.stdout.write(text + "\n")
            sys.stdout.flush()

    return show


def _show_step(record) -> None:
    sys.stdout.write(_step_line(record) + "\n")
    sys.stdout.flush()


def _outcome_rows(m: dict) -> list[tuple[str, str]]:
    """The final table's rows every episode has: primitives, steps, how it ended."""
    prim = m["primitives"]
    text = f"declutter {prim['declutter']}, dilation {prim['dilation']}, push {prim['push']}"
    if m.get("both_arms_steps"):
        text += f" ({m['both_arms_steps']} by both arms at once)"
    return [
        ("primitives", text),
        ("steps", str(m["steps"])),
        ("ended", f"{m['ended']}: {m['end_message']}"),
    ]


def _report(rows: list[tuple[str, str]], m: dict, out: Path) -> int:
    """Print the final table and where the run folder is; the exit status (1 after a fault)."""
    sys.stdout.write("\n| | |\n|---|---|\n")
    for name, value in rows:
        sys.stdout.write(f"| {name} | {value} |\n")
    sys.stdout.write(f"\nwrote {out} (open {out / 'report.html'})\n")
    return 0 if m["ended"] != "fault" else 1


def cmd_hardware_episode(args: argparse.Namespace) -> int:
    """One closed-loop episode on the real YuMi (or a dry run of one); writes the run folder."""
    import time
    from dataclasses import replace

    from app.hardware.real_cell_config import load_real_cell_config
    from app.tree.hardware_episode import run_hardware_episode
    from app.tree.tree_config import load_trace_config

    cell = load_real_cell_config(args.config)
    config = load_trace_config(
        cell.files.perception_file,
        args.robot_config or cell.files.robot_file,
        args.tree_config or cell.files.tree_file,
    )
    config = replace(config, method=args.baseline or "trace")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    kind = "dryrun" if args.dry_run else "yumi"
    out = Path(args.out) if args.out else REPO_ROOT / "runs" / f"episode-{kind}-{stamp}"
    sys.stdout.write(
        f"TRACE on the real cell ({cell.source})"
        + (": dry run, nothing is sent\n" if args.dry_run else "\n")
    )
    episode = run_hardware_episode(
        cell, config, out, dry_run=args.dry_run, display=_show_tree(args), on_step=_show_step
    )
    m = episode.metrics
    assert m is not None
    rows = [
        ("backend", "yumi, dry run" if args.dry_run else "yumi"),
        *_outcome_rows(m),
        ("time", f"{m['wall_s']} s"),
    ]
    if args.dry_run:
        rows.append(
            ("not sent (dry run)", f"{len(episode.dry_run_log)} motions and gripper commands")
        )
    return _report(rows, m, out)


#: the episode's scene options and their defaults in the simulated cell
_SCENE_OPTIONS = {"--tier": "tier", "--seed": "seed", "--clutter": "clutter", "--gui": "gui"}
_SCENE_DEFAULTS = {"tier": 3, "seed": 0, "clutter": "foreground", "gui": False}


def choose_sim_scene(args: argparse.Namespace) -> None:
    """Fill in the simulated scene's defaults for the options not given (the parser leaves
    them None, so that --backend yumi can refuse them when they are)."""
    for name, default in _SCENE_DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, default)


def cmd_episode(args: argparse.Namespace) -> int:
    """One closed-loop episode in the simulated cell (or, with --backend yumi, on the real
    robot); writes the run folder."""
    from app.tree.sim_episode import SimEpisodeSpec, run_sim_episode

    if args.backend == "yumi":
        given = [name for name, value in _SCENE_OPTIONS.items() if getattr(args, value) is not None]
        if given:
            raise TraceError(
                f"{', '.join(given)} choose(s) a simulated scene; the real cell has its own "
                "(drop them, or leave out --backend yumi)"
            )
        return cmd_hardware_episode(args)
    choose_sim_scene(args)
    if args.dry_run:
        raise TraceError(
            "--dry-run is for the real robot (--backend yumi); the simulation moves nothing real"
        )
    config = _config(args)
    spec = SimEpisodeSpec(args.tier, args.seed, args.clutter)
    out = (
        Path(args.out)
        if args.out
        else (REPO_ROOT / "runs" / f"episode-tier{args.tier}-seed{args.seed}-{args.clutter}")
    )
    sys.stdout.write(f"{spec.title}: laying out and settling the scene...\n")
    sys.stdout.flush()
    episode = run_sim_episode(
        spec, config, out, gui=args.gui, display=_show_tree(args), on_step=_show_step
    )
    m = episode.metrics
    assert m is not None
    rows = [
        (
            "scene",
            f"tier {args.tier}, seed {args.seed}, {args.clutter} clutter, "
            f"{episode.scene['cables']} cables, {episode.scene['crossings']} crossings "
            f"({episode.scene['tangential_crossings']} tangential), "
            f"{episode.scene['objects']} objects",
        ),
        ("initial percent correct", f"{m['initial_percent']}"),
        ("final percent correct", f"{m['final_percent']}"),
        ("all cables correct", "yes" if m["all_correct"] else "no"),
        *_outcome_rows(m),
        ("time", f"{m['wall_s']} s wall, {m['sim_s']} s simulated"),
    ]
    return _report(rows, m, out)


def cmd_tree(args: argparse.Namespace) -> int:
    """Print the tree (and render it to a file) without running it."""
    from app.output.tree_render import tree_dot, tree_text, write_tree_files
    from app.tree.root import create_root

    root = create_root(_config(args))
    sys.stdout.write(tree_text(root, show_status=False) + "\n")
    if args.render:
        target = Path(args.render)
        try:
            if target.suffix in (".svg", ".png"):
                written = write_tree_files(root, target.parent, target.stem)
                if target not in written:
                    raise TraceError(
                        f"cannot render {target}: graphviz's 'dot' is not installed; wrote "
                        + ", ".join(str(p) for p in written)
                    )
            else:
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_text(tree_dot(root))
        except OSError as exc:
            raise TraceError(f"{target}: cannot write the tree ({exc.strerror})") from exc
        sys.stdout.write(f"wrote {target}\n")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Seeded episodes per tier; bench.json, bench.md, bench.png."""
    from app.output.bench_chart import bench_markdown
    from app.tree.episode_bench import parse_tiers, run_episode_bench
    from app.tree.tree_config import load_trace_config

    tiers = parse_tiers(args.tiers)
    method = args.baseline or "trace"
    # A bad file is one error now, not a failed trial for every episode.
    load_trace_config(args.config, args.robot_config, args.tree_config)
    out = Path(args.out) if args.out else REPO_ROOT / "runs" / f"bench-{method}-{args.clutter}"
    bench = run_episode_bench(
        tiers,
        args.per_tier,
        args.clutter,
        args.seed,
        args.workers,
        out,
        (args.config, args.robot_config, args.tree_config),
        args.baseline or "trace",
    )
    sys.stdout.write(bench_markdown(bench) + "\n")
    sys.stdout.write(f"wrote {out / 'bench.json'}, bench.md, bench.png, trials.json\n")
    trials = sum(row["trials"] for row in bench["tiers"].values())
    failed = sum(row["failed_trials"] for row in bench["tiers"].values())
    if trials and failed == trials:
        sys.stderr.write(f"error: all {trials} trials failed (trials.json says why)\n")
        return 1
    return 0


def _single_primitive_setup(
    args: argparse.Namespace, folder: str
) -> tuple[list[str], TraceConfig, Path]:
    """What both single-primitive benches read first: tiers, config and the output folder
    (made before the first scene)."""
    from app.tree.episode_bench import parse_tiers
    from app.tree.tree_config import load_trace_config

    tiers = parse_tiers(args.tiers)
    config = load_trace_config(args.config, args.robot_config, args.tree_config)
    return tiers, config, output_folder(args.out, REPO_ROOT / "runs" / folder)


def cmd_bench_push(args: argparse.Namespace) -> int:
    """Single pushes from the same start; push_bench.json and a table per tier."""
    from app.tree.push_bench import push_bench_markdown, run_push_bench

    tiers, config, out = _single_primitive_setup(args, "bench-push")
    _, rows = run_push_bench(
        tiers, args.scenes, args.pushes, args.seed, config, out, args.pictures, args.workers
    )
    sys.stdout.write(push_bench_markdown(rows))
    sys.stdout.write(
        f"(seed {args.seed}: the closed-loop bench's scenes, no objects; each push from the "
        f"scene's first state; change in percent correct: mean ± standard deviation)\n"
    )
    sys.stdout.write(f"wrote {out / 'push_bench.json'}\n")
    return 0


def cmd_bench_dilation(args: argparse.Namespace) -> int:
    """Single Cluster Dilations from the same start; dilation_bench.json and a table per
    tier."""
    from app.tree.dilation_bench import REACH_WIDTHS, dilation_bench_markdown, run_dilation_bench

    tiers, config, out = _single_primitive_setup(args, "bench-dilation")
    _, rows = run_dilation_bench(
        tiers, args.scenes, args.dilations, args.seed, config, out, args.pictures, args.workers
    )
    sys.stdout.write(dilation_bench_markdown(rows))
    sys.stdout.write(
        f"(seed {args.seed}: the closed-loop bench's scenes, no objects; each dilation from "
        f"the scene's first state; at p*, within {REACH_WIDTHS:g} cable widths; change in "
        f"percent correct: mean ± standard deviation)\n"
    )
    sys.stdout.write(f"wrote {out / 'dilation_bench.json'}\n")
    return 0


def _add_single_primitive_options(
    p: argparse.ArgumentParser, per_scene: str, default: int, json_name: str, picture_help: str
) -> None:
    """The options both single-primitive benches take; ``per_scene`` names the count of
    primitives per scene (``pushes``, ``dilations``)."""
    p.add_argument("--tiers", default="3,4", help="e.g. 3,4 or stress6")
    p.add_argument("--scenes", type=count_arg, default=3, help="scenes per tier (default 3)")
    p.add_argument(
        f"--{per_scene}",
        type=count_arg,
        default=default,
        help=f"{per_scene} per scene (default {default})",
    )
    p.add_argument("--seed", type=seed_arg, default=0)
    p.add_argument("--workers", type=count_arg, default=1, help="scenes run in parallel")
    p.add_argument("--out", help=f"write {json_name} here (default: runs/{p.prog.split()[-1]})")
    p.add_argument("--pictures", action="store_true", help=picture_help)
    _add_config_options(p)


def _add_baseline_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--baseline",
        choices=("one-way",),
        help="run the ablation's baseline instead of TRACE: one-way tracing, heuristic triggers",
    )


def _add_config_options(p: argparse.ArgumentParser, real_cell: bool = False) -> None:
    help_text = "a perception YAML overriding robot_config/perception.yaml"
    if real_cell:
        help_text += "; with --backend yumi, the real cell's file instead (it names the rest)"
    p.add_argument("--config", help=help_text)
    p.add_argument("--robot-config", help="a robot YAML instead of robot_config/robot.yaml")
    p.add_argument("--tree-config", help="a tree YAML instead of robot_config/tree.yaml")


def add_episode_commands(sub) -> None:
    """The ``episode``, ``tree`` and ``bench`` subcommands."""
    p = sub.add_parser(
        "episode", help="one closed-loop episode in the simulated cell (the default command)"
    )
    # The scene options default to None so that --backend yumi can tell they were given.
    p.add_argument("--tier", type=int, choices=(1, 2, 3, 4), help="default 3")
    p.add_argument("--seed", type=seed_arg, help="default 0")
    p.add_argument("--clutter", choices=CLUTTER, help="default foreground")
    p.add_argument("--gui", action="store_true", default=None, help="show pybullet's window")
    p.add_argument("--out", help="run folder (default: runs/episode-tier<T>-seed<S>-<clutter>)")
    p.add_argument("--quiet-tree", action="store_true", help="do not print the tree as it changes")
    p.add_argument(
        "--backend",
        choices=("pybullet", "yumi"),
        default="pybullet",
        help="the simulated cell (default) or the real YuMi; with yumi, --config names the real "
        "cell's file (default robot_config/cell_real.yaml), and --tier/--seed/--clutter/--gui "
        "are refused",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="with --backend yumi: connect, read the robot's state, plan and check every motion, "
        "send nothing that moves",
    )
    _add_config_options(p, real_cell=True)
    _add_baseline_option(p)
    p.set_defaults(func=cmd_episode)

    p = sub.add_parser("tree", help="print the behaviour tree (and render it) without running it")
    p.add_argument("--render", metavar="FILE", help="write FILE: .dot, or .svg/.png (graphviz)")
    _add_config_options(p)
    _add_baseline_option(p)
    p.set_defaults(func=cmd_tree)

    p = sub.add_parser("bench", help="closed-loop episodes per tier, measured like the paper")
    p.add_argument("--tiers", default="1,2,3,4", help="e.g. 1,2,3,4 or stress6,stress8")
    p.add_argument("--per-tier", type=count_arg, default=5)
    p.add_argument("--clutter", choices=CLUTTER, default="none")
    p.add_argument("--seed", type=seed_arg, default=0)
    p.add_argument("--workers", type=count_arg, default=1, help="episodes run in parallel")
    p.add_argument("--out", help="output folder (default: runs/bench-<clutter>)")
    _add_config_options(p)
    _add_baseline_option(p)
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser(
        "bench-push",
        help="single Divergence Pushes from the same start, push by push: the change in percent "
        "correct, how far the two cables still lie side by side, displacements",
    )
    _add_single_primitive_options(
        p,
        "pushes",
        3,
        "push_bench.json",
        "also write each push's picture: the image around it before and after, side by side",
    )
    p.set_defaults(func=cmd_bench_push)

    p = sub.add_parser(
        "bench-dilation",
        help="single Cluster Dilations from the same start, one by one: the clearance, free "
        "room and cables around p* before and after, the change in percent correct",
    )
    _add_single_primitive_options(
        p,
        "dilations",
        2,
        "dilation_bench.json",
        "also write each dilation's picture: the image around p* before and after",
    )
    p.set_defaults(func=cmd_bench_dilation)
