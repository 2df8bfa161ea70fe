"""The command line: ``python run.py [subcommand] ...``.

Every error a user can cause (a bad image, a bad config, a malformed file) ends in one line on
stderr and a non-zero exit status, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from app.cli_types import count_arg, count_or_none_arg, output_folder, seed_arg, share_arg
from app.config import SEGMENTERS
from app.episode_cli import add_episode_commands
from app.errors import InputImageError, TraceError
from app.learning import train_junction
from app.learning.train_segmenter import add_training_arguments, train_from_args
from app.real_cell_cli import add_real_cell_commands
from app.robot.robot_config import WorkspaceConfig
from app.scenes.backdrops import BACKDROPS
from app.scenes.tint import parse_colours, render_look

logger = logging.getLogger("trace")

REPO_ROOT = Path(__file__).resolve().parent.parent


def _parse_point(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y (e.g. 151,470), got {text!r}") from None
    return x, y


#: ``trace`` traces a picture's redraws side by side from this size up: the draw pool's
#: processes take about 2 s to start (their imports), more than a smaller picture's draws take
#: (docs/MEASUREMENTS.md, "A picture's draws traced side by side").
DRAW_POOL_MIN_PIXELS = 1_000_000


def cmd_trace(args: argparse.Namespace) -> int:
    """Trace every cable in one image; write traces.json and overlay.png."""
    from app.config import load_perception_config
    from app.image_io import load_image
    from app.output.debug_images import distance_picture, ridge_picture
    from app.output.overlay import draw_overlay
    from app.output.traces_json import write_traces
    from app.perception.cable_distance import NoPlan, cable_distance
    from app.perception.draw_pool import DrawPool
    from app.perception.pipeline import perceive

    cfg = load_perception_config(args.config)
    if args.segmenter is not None:
        cfg = cfg.with_segmentation(segmenter=args.segmenter)
    if args.redraws is not None:
        cfg = dataclasses.replace(
            cfg, redraws=dataclasses.replace(cfg.redraws, copies=args.redraws)
        )
    image_path = Path(args.image)
    rgb = load_image(image_path)
    h, w = rgb.shape[:2]
    for x, y in args.starts or ():
        if not (0 <= x <= w - 1 and 0 <= y <= h - 1):
            raise InputImageError(f"start point {x:g},{y:g} lies outside the {w}x{h} image")
    with DrawPool.for_redraws(cfg.redraws, h * w >= DRAW_POOL_MIN_PIXELS) as draws:
        result = perceive(rgb, cfg, starts=args.starts, draws=draws)
    out = output_folder(args.out, REPO_ROOT / "runs" / f"trace-{image_path.stem}")
    write_traces(result, image_path.name, out / "traces.json")
    ridges = None
    if args.ridges or args.debug is not None:
        # The pipeline keeps the distance transform only when it had a point to plan for.
        cdt = result.cdt or cable_distance(result.segmentation, (w, h))
        ridges = ridge_picture(cdt, cfg.plans)
    overlay = draw_overlay(rgb, result, ridges if args.ridges else None)
    cv2.imwrite(str(out / "overlay.png"), cv2.cvtColor(overlay, cv2.COLOR_RGB2BGR))
    if args.debug is not None:
        dbg = output_folder(args.debug or None, out / "debug")
        cv2.imwrite(str(dbg / "mask.png"), result.segmentation.mask * 255)
        if result.segmentation.probability is not None:
            prob = np.clip(result.segmentation.probability * 255.0 + 0.5, 0, 255)
            cv2.imwrite(str(dbg / "probability.png"), prob.astype(np.uint8))
        cdt_rgb = distance_picture(cdt, result.cable_width_px)
        cv2.imwrite(str(dbg / "cdt.png"), cv2.cvtColor(cdt_rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(dbg / "ridges.png"), ridges.astype(np.uint8) * 255)

    resolved = sum(c.resolved for c in result.cables)
    kinds = [d.kind.value for d in result.divergence_points]
    paired = len(result.paired_connectors)
    seen = (
        f"cable width {result.cable_width_px:.1f} px, {result.polarity.value.replace('_', ' ')} "
        f"({result.segmentation.source} mask{_picture_note(result.segmentation.picture)})"
        if result.cable_width_px > 0
        else "no cables found"
    )
    lines = [
        f"{image_path.name}: {w}x{h}, {seen}",
        f"hubs {len(result.hubs)}, connectors {len(result.connectors)} "
        f"({paired} paired), cables reported {len(result.cables)} ({resolved} resolved)",
    ]
    if result.draw_untraced_shares:
        shares = ", ".join(f"{100 * v:.1f}%" for v in result.draw_untraced_shares)
        which = "the image itself" if result.draw == 0 else f"noisy copy {result.draw}"
        counts = (
            f"; backward disagreements {', '.join(map(str, result.draw_disagreements))}"
            if result.draw_disagreements
            else ""
        )
        lines.append(f"redraws: kept {which} (untraced cable per draw: {shares}{counts})")
    if result.second_tries:
        first, last = result.second_tries[0].before, result.second_tries[-1].after
        lines.append(
            f"second tries: {len(result.second_tries)} kept (agreeing pairs {first.agreeing} -> "
            f"{last.agreeing}, untraced cable {100 * first.untraced_share:.1f}% -> "
            f"{100 * last.untraced_share:.1f}%)"
        )
    for cab in result.cables:
        a, b = cab.connectors
        end = f"connector {b}" if b is not None else f"stopped ({cab.stop.value.replace('_', ' ')})"
        lines.append(
            f"  cable {cab.id}: connector {a} -> {end}{'  (resolved)' if cab.resolved else ''}"
        )
    t = result.timing_s
    draws = len(result.draw_untraced_shares)
    stages = "the kept draw's " if draws else ""
    lines.append(
        f"time {t['total']:.3f} s{f' for {draws} draws' if draws else ''} ({stages}segmentation "
        f"{t['segmentation']:.3f}, connectors {t['connectors']:.3f}, tracing "
        f"{t['tracing']:.3f}, analysis {t['analysis']:.3f}), {t['per_cable']:.3f} s per cable"
    )
    if kinds:
        planned = [p for p in result.plans if not isinstance(p, NoPlan)]
        lines.append(
            f"divergence points {len(kinds)} ({kinds.count('tangential')} tangential, "
            f"{kinds.count('cluster')} cluster), {len(planned)} with a motion plan"
        )
    if result.cable_width_px > 0:
        u = result.untraced
        lines.append(
            f"untraced cable {100 * u.share:.1f}% ({u.length_px:.0f} px in "
            f"{len(u.stretches)} stretch(es), dashed red on the overlay)"
        )
    for warning in result.warnings:
        lines.append(f"warning: {warning}")
    lines.append(f"wrote {out / 'traces.json'} and {out / 'overlay.png'}")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


def cmd_score(args: argparse.Namespace) -> int:
    """Score a traces.json against a scene ground truth (CONTRACTS.md §3)."""
    from app.evaluation.ground_truth import load_ground_truth, load_predicted_paths
    from app.evaluation.metric import score_scene

    gt = load_ground_truth(args.ground_truth)
    predicted = load_predicted_paths(args.traces)
    score = score_scene(gt, predicted)
    if args.json:
        sys.stdout.write(json.dumps(score.to_dict(), indent=2) + "\n")
        return 0
    lines = [
        f"percent correct: {score.percent_correct:.1f}%",
        f"cables fully correct: {score.cables_fully_correct} of {len(score.cables)}",
        f"connector pairs correct: {score.pairs_correct} of {len(score.cables)}",
        f"hallucinated cables: {score.hallucinated} (of {score.n_predicted} predicted paths)",
    ]
    for c in score.cables:
        lines.append(
            f"  cable {c.cable_id}: {100.0 * c.credit_px / max(c.length_px, 1e-9):5.1f}% "
            f"(from first end {c.followed_from_first_px:.0f} px, from second end "
            f"{c.followed_from_second_px:.0f} px, of {c.length_px:.0f} px)"
        )
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


def cmd_scene(args: argparse.Namespace) -> int:
    """Render a test scene and its ground truth: in the simulated cell, or synthetic."""
    from app.output.ground_truth_overlay import draw_ground_truth

    if args.renderer == "sim":
        image, gt = _sim_scene(args)
    else:
        image, gt = _synthetic_scene(args)
    out = output_folder(args.out, REPO_ROOT / "runs" / "scenes")
    stem = f"{args.renderer}_tier{args.tier}_seed{args.seed}"
    image_path = out / f"{stem}.{args.format}"
    quality = [cv2.IMWRITE_JPEG_QUALITY, 92] if args.format == "jpg" else []
    cv2.imwrite(str(image_path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR), quality)
    (out / f"{stem}.json").write_text(json.dumps(gt) + "\n", "utf-8")
    check = draw_ground_truth(image, gt)
    cv2.imwrite(str(out / f"{stem}_truth.png"), cv2.cvtColor(check, cv2.COLOR_RGB2BGR))
    sys.stdout.write(
        f"{args.renderer} tier {args.tier} seed {args.seed}: {len(gt['cables'])} cables, "
        f"{gt['crossings']} crossings ({gt['tangential_crossings']} tangential), "
        f"{len(gt.get('objects', []))} objects\n"
        f"wrote {image_path}, {out / (stem + '.json')} and {out / (stem + '_truth.png')}\n"
    )
    return 0


def _picture_note(picture: str) -> str:
    """How the segmenters saw a coloured picture, for the trace summary ("" for as it is)."""
    return "" if picture == "as is" else f"; a coloured picture, segmented by its {picture}"


def _synthetic_scene(args: argparse.Namespace) -> tuple:
    from app.scenes.synthetic import tier_spec

    if args.clutter != "none":
        raise TraceError("--clutter needs the simulated cell (--renderer sim)")
    spec = tier_spec(
        args.tier,
        args.width,
        args.height,
        curve_style=args.style,
        backdrop=args.backdrop,
        rim_strength=args.rim,
        shading=args.shading,
    )
    if args.polarity:
        spec = dataclasses.replace(spec, polarity=args.polarity)
    if args.colours and args.polarity:
        raise TraceError("--colours set the polarity themselves: give one or the other")
    return render_look(spec, args.seed, args.colours)


def _sim_scene(args: argparse.Namespace) -> tuple:
    from app.sim.sim_scene import render_sim_scene

    if _synthetic_look_given(args):
        raise TraceError(
            "--polarity, --style, --backdrop, --rim, --shading and --colours are options of the "
            "synthetic renderer"
        )
    return render_sim_scene(args.tier, args.seed, args.clutter, (args.width, args.height))


def cmd_bench_perception(args: argparse.Namespace) -> int:
    """Benchmark perception over generated scenes: percent correct and time per cable."""
    from app.evaluation.perception_bench import run_perception_bench

    table = run_perception_bench(
        tiers=args.tiers,
        per_tier=args.per_tier,
        seed=args.seed,
        width=args.width,
        height=args.height,
        curve_style=args.style,
        rim_strength=args.rim,
        shading=args.shading,
        config_path=args.config,
        samples_dir=args.samples,
        out_dir=Path(args.out) if args.out else None,
        renderer=args.renderer,
        clutter=args.clutter,
        backdrop=args.backdrop,
        segmenters=args.segmenters,
        threads=args.threads,
        polarity=args.polarity or "light_on_dark",
        given_starts=args.true_starts,
        grey=args.grey,
        noise_check_sigma=args.noise_check,
        noise_copies=args.noise_copies,
        colours=args.colours,
    )
    sys.stdout.write(table + "\n")
    return 0


def cmd_bench_robot(args: argparse.Namespace) -> int:
    """Benchmark the robot's kinematics: IK, FK and trajectory planning times."""
    from app.robot.kinematics_bench import kinematics_benchmark
    from app.robot.robot_config import load_robot_config

    if args.n < 1:
        raise TraceError(f"--n must be at least 1, got {args.n}")
    cfg = load_robot_config(args.config)
    rows = kinematics_benchmark(args.n, args.seed, cfg)
    shown = [
        (
            name.removesuffix("_ms").replace("_", " "),
            f"{100 * value:.1f}%" if name.endswith("fraction") else f"{value:.3f} ms",
        )
        for name, value in rows
    ]
    _write_table(shown, f"({args.n} random targets in the workspace, seed {args.seed})")
    return 0


def cmd_reach(args: argparse.Namespace) -> int:
    """Measure how far out the arms reach and suggest the workspace footprint from it."""
    from app.robot.kinematics import YumiKinematics
    from app.robot.reach import far_reach, suggested_footprint
    from app.robot.robot_config import load_robot_config

    for name in ("y_step", "step", "margin"):
        if getattr(args, name) <= 0.0:
            raise TraceError(f"--{name.replace('_', '-')} must be positive")
    cfg = load_robot_config(args.config)
    kin = YumiKinematics(cfg)
    ws = cfg.workspace
    abs_ys = np.arange(0.0, max(abs(ws.y_min_m), ws.y_max_m) + 1e-9, args.y_step)
    edges = far_reach(kin, cfg, abs_ys, step_m=args.step)
    lines = [
        "| distance from the midline, m | far edge reached, m | the footprint's far edge, m |",
        "|---|---|---|",
    ]
    for e in edges:
        reached = "-" if e.far_x_m is None else f"{e.far_x_m:.2f}"
        lines.append(f"| {e.abs_y_m:.2f} | {reached} | {_footprint_far_x(ws, e.abs_y_m)} |")
    sys.stdout.write("\n".join(lines) + "\n")
    sys.stdout.write(
        f"(the last x, every {args.step} m out from x = {ws.x_min_m:.2f}, where one arm or the "
        "other reaches both sides with the gripper down at six yaws, at the contact floor, "
        "half way up and the top)\n"
    )
    suggested = suggested_footprint(edges, ws.x_min_m, args.margin)
    sys.stdout.write(
        f"\nA footprint for robot.yaml, its far edge {args.margin} m inside that reach (at "
        f"least {suggested.least_margin_m:.3f} m where the reach dents in):\n\n"
        "  footprint_xy_m:\n" + "".join(f"    - [{x}, {y}]\n" for x, y in suggested.corners)
    )
    return 0


def _footprint_far_x(ws: WorkspaceConfig, abs_y: float) -> str:
    """The footprint's far edge at ``abs_y`` from the midline, on the nearer side."""
    far = [ws.far_edge_x_m(y) for y in (abs_y, -abs_y)]
    return "-" if None in far else f"{min(x for x in far if x is not None):.3f}"


def cmd_bench_sim(args: argparse.Namespace) -> int:
    """Benchmark the simulated cell: one push's real-time factor, an idle second, a capture."""
    from app.backends.sim_bench import sim_benchmark

    rows = [(name, f"{value:.3f}") for name, value in sim_benchmark(args.seed)]
    _write_table(rows, f"(tier-4 scene of seed {args.seed}; times in seconds)")
    return 0


def cmd_bench_scenes(args: argparse.Namespace) -> int:
    """Crossings and tangential crossings of the simulated cell's scenes, per tier."""
    from app.progress import show_progress
    from app.sim.scene_statistics import scene_statistics, statistics_markdown
    from app.tree.episode_bench import parse_tiers, tier_and_cables

    tiers = [(key, *tier_and_cables(key)) for key in parse_tiers(args.tiers)]
    seeds = range(args.seed, args.seed + args.seeds)
    rows = scene_statistics(tiers, seeds, lambda done, total: show_progress(done, total, "scenes"))
    sys.stdout.write(
        statistics_markdown(rows)
        + f"\n(seeds {seeds.start}-{seeds.stop - 1}, no objects; mean ± standard deviation "
        "(range) of the counts on the settled true centrelines)\n"
    )
    return 0


def cmd_train_segmenter(args: argparse.Namespace) -> int:
    logging.getLogger("app.learning").setLevel(logging.DEBUG if args.verbose else logging.INFO)
    return train_from_args(args)


def cmd_train_junction(args: argparse.Namespace) -> int:
    logging.getLogger("app.learning").setLevel(logging.DEBUG if args.verbose else logging.INFO)
    return train_junction.train_from_args(args)


def _write_table(rows: Sequence[tuple[str, str]], footer: str) -> None:
    """Print a two-column measurement table (markdown) and a footer line."""
    lines = ["| measurement | value |", "|---|---|"]
    lines += [f"| {name} | {value} |" for name, value in rows]
    sys.stdout.write("\n".join([*lines, footer]) + "\n")


def _redraw_count(text: str) -> int:
    from app.config import RedrawConfig

    lo, hi = next(f for f in dataclasses.fields(RedrawConfig) if f.name == "copies").metadata[
        "range"
    ]
    try:
        k = int(text)
    except ValueError:
        k = -1
    if not lo <= k <= hi:
        raise argparse.ArgumentTypeError(
            f"redraws must be a whole number from {lo} to {hi}, got {text!r}"
        )
    return k


def _segmenters(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    bad = [n for n in names if n not in SEGMENTERS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"segmenters are {', '.join(SEGMENTERS)}; got {text!r}")
    return names


def _add_synthetic_look(p: argparse.ArgumentParser) -> None:
    """The synthetic renderer's options, shared by the scene and benchmark commands."""
    p.add_argument(
        "--style",
        choices=("smooth", "wild"),
        default="smooth",
        help="synthetic only: smooth cables, or wild ones (tight hairpins and teardrops)",
    )
    p.add_argument(
        "--polarity",
        choices=("light_on_dark", "dark_on_light"),
        help="synthetic only: light cables on a dark table (the default) or dark on light",
    )
    p.add_argument(
        "--backdrop",
        choices=BACKDROPS,
        default="plain",
        help="synthetic only: a plain table, or a cluttered one (wood, prints, paper, stickers, "
        "thin lines, shadows)",
    )
    p.add_argument(
        "--rim",
        type=share_arg,
        default=1.0,
        help="synthetic only: strength of the thin dark rim along the cables' edges, 0-1 "
        "(default 1; 0: nothing marks which cable lies on top but the shading)",
    )
    p.add_argument(
        "--shading",
        type=share_arg,
        default=1.0,
        help="synthetic only: strength of the tube shading (the brighter centre), 0-1 "
        "(default 1; 0: flat cables)",
    )
    p.add_argument(
        "--colours",
        type=_colours,
        metavar="R,G,B/R,G,B",
        help="synthetic only: the cables in the first colour on a table of the second, 0-255 "
        "(for example 200,45,40/70,130,80: red cables on a green mat; not with --polarity)",
    )


def _colours(text: str):
    try:
        return parse_colours(text)
    except TraceError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _synthetic_look_given(args: argparse.Namespace) -> bool:
    """Whether any of the synthetic renderer's look options differs from its default."""
    return bool(
        args.polarity
        or args.style != "smooth"
        or args.backdrop != "plain"
        or args.rim != 1.0
        or args.shading != 1.0
        or args.colours
    )


def _tiers(text: str) -> list[int]:
    try:
        tiers = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected tiers like 1,2,3,4, got {text!r}") from None
    if not tiers or any(t not in (1, 2, 3, 4) for t in tiers):
        raise argparse.ArgumentTypeError(f"tiers are 1 to 4, got {text!r}")
    return tiers


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (exit status 2), like every error."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="run.py",
        description="TRACE: trace every monochrome cable in an overhead image.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    p = sub.add_parser("trace", help="trace every cable in one image")
    p.add_argument("image", help="the overhead RGB image (PNG, JPEG, TIFF, ...)")
    p.add_argument("--out", help="output folder (default: runs/trace-<image name>)")
    p.add_argument(
        "--starts",
        nargs="+",
        type=_parse_point,
        metavar="X,Y",
        help="trace from these points instead of the connectors found in the image",
    )
    p.add_argument("--config", help="a perception YAML overriding robot_config/perception.yaml")
    p.add_argument(
        "--segmenter", choices=SEGMENTERS, help="override the config's segmentation.segmenter"
    )
    p.add_argument(
        "--redraws",
        type=_redraw_count,
        metavar="K",
        help="also trace K noisy copies of the image and keep the answer that leaves the least "
        "cable untraced (K+1 times the time; overrides the config's redraws.copies)",
    )
    p.add_argument(
        "--debug",
        nargs="?",
        const="",
        metavar="DIR",
        help="also write intermediate images: the cable mask, the learned segmenter's "
        "probability map, the Cable Distance Transform and its ridges (default: OUT/debug)",
    )
    p.add_argument(
        "--ridges", action="store_true", help="draw the ridges of the Cable Distance Transform"
    )
    p.set_defaults(func=cmd_trace)

    p = sub.add_parser("score", help="score traces.json against a scene's ground truth")
    p.add_argument("ground_truth", help="scene.json (CONTRACTS.md §2)")
    p.add_argument("traces", help="traces.json (CONTRACTS.md §1)")
    p.add_argument("--json", action="store_true", help="print the full score as JSON")
    p.set_defaults(func=cmd_score)

    p = sub.add_parser("scene", help="render a test scene with its ground truth")
    p.add_argument(
        "--renderer",
        choices=("sim", "synthetic"),
        default="sim",
        help="the simulated cell (pybullet, default) or the fast synthetic drawing",
    )
    p.add_argument("--tier", type=int, choices=(1, 2, 3, 4), default=3)
    p.add_argument("--seed", type=seed_arg, default=0)
    p.add_argument(
        "--clutter",
        choices=("none", "foreground", "background"),
        default="none",
        help="objects on the cables, or a textured table (simulated cell only)",
    )
    p.add_argument("--width", type=int, default=1920)
    p.add_argument("--height", type=int, default=1080)
    _add_synthetic_look(p)
    p.add_argument("--format", choices=("png", "jpg"), default="png")
    p.add_argument("--out", help="output folder (default: runs/scenes)")
    p.set_defaults(func=cmd_scene)

    p = sub.add_parser(
        "bench-perception", help="percent correct and time per cable over generated scenes"
    )
    p.add_argument("--tiers", type=_tiers, default=[1, 2, 3, 4])
    p.add_argument(
        "--per-tier",
        type=count_or_none_arg,
        default=10,
        help="generated scenes per tier (0: none, only the --samples folder)",
    )
    p.add_argument("--seed", type=seed_arg, default=0)
    p.add_argument("--width", type=int, default=1920)
    p.add_argument("--height", type=int, default=1080)
    _add_synthetic_look(p)
    p.add_argument(
        "--renderer",
        choices=("synthetic", "sim"),
        default="synthetic",
        help="the fast synthetic drawings (default) or scenes from the simulated cell",
    )
    p.add_argument(
        "--clutter",
        choices=("none", "foreground", "background"),
        default="none",
        help="simulated cell only: objects on the cables, or a textured table",
    )
    p.add_argument(
        "--segmenters",
        type=_segmenters,
        help="comma-separated segmenters to compare on the same scenes (default: the config's)",
    )
    p.add_argument(
        "--true-starts",
        action="store_true",
        help="trace from both true ends of every cable (like trace --starts), not from the "
        "connectors found in the image",
    )
    p.add_argument("--grey", action="store_true", help="turn every image grey before tracing")
    p.add_argument(
        "--noise-check",
        type=float,
        metavar="SIGMA",
        help="also trace every scene from copies with SIGMA grey levels of Gaussian noise "
        "added, and report the copies' percent correct and their mean change per scene",
    )
    p.add_argument(
        "--noise-copies",
        type=count_arg,
        default=1,
        metavar="N",
        help="with --noise-check: this many noisy copies of every scene (default 1)",
    )
    p.add_argument(
        "--threads",
        type=int,
        help="threads for OpenCV and onnxruntime (1: the time on one core)",
    )
    p.add_argument("--config", help="a perception YAML overriding the default")
    p.add_argument("--samples", help="also score the scenes (image + JSON pairs) in this folder")
    p.add_argument("--out", help="write bench_perception.json here")
    p.set_defaults(func=cmd_bench_perception)

    p = sub.add_parser("bench-robot", help="IK, FK and trajectory planning times of the YuMi")
    p.add_argument("--n", type=int, default=300, help="random targets (default 300)")
    p.add_argument("--seed", type=seed_arg, default=0)
    p.add_argument("--config", help="a robot YAML instead of robot_config/robot.yaml")
    p.set_defaults(func=cmd_bench_robot)

    p = sub.add_parser(
        "reach",
        help="how far out the arms reach over the table (the IK), and a workspace footprint",
    )
    p.add_argument("--config", help="a robot YAML instead of robot_config/robot.yaml")
    p.add_argument("--y-step", type=float, default=0.05, help="|y| spacing, m (default 0.05)")
    p.add_argument("--step", type=float, default=0.01, help="x spacing of the scan, m (0.01)")
    p.add_argument(
        "--margin", type=float, default=0.02, help="the footprint inside the reach, m (0.02)"
    )
    p.set_defaults(func=cmd_reach)

    p = sub.add_parser(
        "bench-sim", help="the simulated cell's speed: a push's real-time factor, a capture"
    )
    p.add_argument("--seed", type=seed_arg, default=0)
    p.set_defaults(func=cmd_bench_sim)

    p = sub.add_parser(
        "bench-scenes",
        help="crossings and tangential crossings of the simulated cell's scenes, per tier",
    )
    p.add_argument("--tiers", default="1,2,3,4", help="e.g. 1,2,3,4 or stress6,stress8")
    p.add_argument("--seeds", type=count_arg, default=20, help="scenes per tier (default 20)")
    p.add_argument("--seed", type=seed_arg, default=0, help="the first seed")
    p.set_defaults(func=cmd_bench_scenes)

    p = sub.add_parser(
        "train-segmenter",
        help="train the learned segmenter on generated scenes and export it to ONNX (needs torch)",
    )
    add_training_arguments(p)
    p.set_defaults(func=cmd_train_segmenter)

    p = sub.add_parser(
        "train-junction",
        help="train the tracer's junction guide on generated scenes and export it to ONNX "
        "(needs torch)",
    )
    train_junction.add_training_arguments(p)
    p.set_defaults(func=cmd_train_junction)

    add_episode_commands(sub)
    add_real_cell_commands(sub)
    parser.set_defaults(commands=tuple(sub.choices))
    return parser


def _with_default_command(parser: argparse.ArgumentParser, argv: Sequence[str]) -> list[str]:
    """``argv`` with ``episode`` put in when it names no command: ``python run.py`` and
    ``python run.py --tier 2 --gui`` run an episode."""
    tokens = list(argv)
    commands = parser.get_default("commands")
    if any(t in commands for t in tokens) or any(t in ("-h", "--help") for t in tokens):
        return tokens
    top = [t for t in tokens if t in ("-v", "--verbose")]
    return top + ["episode"] + [t for t in tokens if t not in ("-v", "--verbose")]


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else argv
    args = parser.parse_args(_with_default_command(parser, argv))
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    started = time.perf_counter()
    try:
        code = args.func(args)
    except TraceError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    except Exception as exc:  # a defect, not a user error: still one line, details on -v
        logger.debug("internal error", exc_info=True)
        sys.stderr.write(f"internal error: {type(exc).__name__}: {exc} (run with -v for details)\n")
        return 3
    logger.debug("%s finished in %.2f s", args.command, time.perf_counter() - started)
    return code
