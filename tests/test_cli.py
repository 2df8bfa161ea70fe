"""The command line as a user meets it (CONTRACTS.md §1, §3, §5): ``python run.py ...``.

Bad inputs run in a real subprocess (what the user sees on stderr, exit status, no traceback);
the many good-input variants run in-process through ``app.cli.main`` where that is cheaper.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import yaml

from app.cli import main
from app.robot.robot_config import check_footprint
from app.scenes.synthetic import render_scene, tier_spec

REPO_ROOT = Path(__file__).resolve().parent.parent
WIDTH, HEIGHT = 640, 360
MAX_POINT_GAP_PX = 5.0  # "points at most a few pixels apart" (§1)
CLI_TIMEOUT_S = 120


# ---------------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------------


def run_cli(*args: str | Path) -> subprocess.CompletedProcess[str]:
    """``python run.py ARGS`` from the repo root, as a user would type it."""
    return subprocess.run(
        [sys.executable, "run.py", *map(str, args)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=CLI_TIMEOUT_S,
    )


def write_bgr(path: Path, rgb_or_gray: np.ndarray) -> Path:
    img = rgb_or_gray
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_RGBA2BGRA)
    assert cv2.imwrite(str(path), img), f"test setup: cannot write {path}"
    return path


def _no_nan(name: str) -> Any:
    raise AssertionError(f"traces.json holds {name}: not valid JSON")


def read_traces(path: Path) -> dict[str, Any]:
    """Parse traces.json strictly (NaN / Infinity are not JSON)."""
    assert path.is_file(), f"{path} was not written"
    return json.loads(path.read_text(encoding="utf-8"), parse_constant=_no_nan)


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _is_xy(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_is_num(c) for c in v)


def check_traces_document(doc: dict[str, Any], image_name: str, w: int, h: int) -> None:
    """Assert that ``doc`` follows CONTRACTS.md §1 for an image of w x h px."""
    for key in (
        "image",
        "width",
        "height",
        "connectors",
        "hubs",
        "cables",
        "divergence_points",
        "objects",
        "timing_s",
        "version",
    ):
        assert key in doc, f"traces.json lacks {key!r}"
    assert doc["image"] == image_name
    assert doc["width"] == w and doc["height"] == h
    assert isinstance(doc["version"], str) and doc["version"]

    hub_ids = []
    for hub in doc["hubs"]:
        assert set(hub) >= {"id", "box"}
        box = hub["box"]
        assert isinstance(box, list) and len(box) == 4 and all(_is_num(v) for v in box), hub
        assert box[0] < box[2] and box[1] < box[3], f"hub box {box} is not [x0, y0, x1, y1]"
        hub_ids.append(hub["id"])
    assert len(set(hub_ids)) == len(hub_ids), "hub ids repeat"

    conn_xy: dict[int, list[float]] = {}
    for c in doc["connectors"]:
        assert set(c) >= {"id", "xy", "hub", "score"}
        assert isinstance(c["id"], int) and c["id"] not in conn_xy, c
        assert _is_xy(c["xy"]), c
        assert -0.5 <= c["xy"][0] <= w - 0.5 and -0.5 <= c["xy"][1] <= h - 0.5, c
        assert c["hub"] is None or c["hub"] in hub_ids, c
        assert _is_num(c["score"]) and 0.0 <= c["score"] <= 1.0, c
        conn_xy[c["id"]] = c["xy"]

    cable_ids = []
    resolved_pairs = []
    for cab in doc["cables"]:
        assert set(cab) >= {"id", "connectors", "resolved", "path"}
        cable_ids.append(cab["id"])
        assert isinstance(cab["resolved"], bool)
        first, second = cab["connectors"]  # exactly two entries
        assert first in conn_xy, f"cable {cab['id']} starts at unknown connector {first}"
        assert second is None or second in conn_xy, cab["connectors"]
        path = cab["path"]
        assert isinstance(path, list) and all(_is_xy(p) for p in path), f"cable {cab['id']}"
        assert len(path) >= 1
        pts = np.asarray(path, dtype=float)
        assert np.all(pts[:, 0] >= -0.5) and np.all(pts[:, 0] <= w - 0.5), "path leaves image"
        assert np.all(pts[:, 1] >= -0.5) and np.all(pts[:, 1] <= h - 0.5), "path leaves image"
        if len(pts) > 1:
            gaps = np.hypot(*np.diff(pts, axis=0).T)
            assert gaps.max() <= MAX_POINT_GAP_PX, f"cable {cab['id']}: gap {gaps.max():.1f} px"
        # The path starts at the cable's first connector.
        assert math.dist(pts[0], conn_xy[first]) <= 2.0, f"cable {cab['id']} starts elsewhere"
        if cab["resolved"]:
            assert second is not None, "a resolved cable names its partner"
            resolved_pairs.append(frozenset((first, second)))
    assert len(set(cable_ids)) == len(cable_ids), "cable ids repeat"
    assert len(set(resolved_pairs)) == len(resolved_pairs), "a resolved pair is reported twice"

    for d in doc["divergence_points"]:
        assert _is_xy(d["xy"]) and d["kind"] in ("tangential", "cluster")
    assert isinstance(doc["objects"], list)
    t = doc["timing_s"]
    assert _is_num(t["total"]) and _is_num(t["per_cable"])
    assert 0.0 <= t["per_cable"] <= t["total"] + 1e-3


def assert_no_cables(doc: dict[str, Any]) -> None:
    assert doc["cables"] == [], f"{len(doc['cables'])} cables reported in an empty picture"


def one_line(stderr: str) -> bool:
    return len(stderr.strip("\n").splitlines()) == 1


# ---------------------------------------------------------------------------------------------
# Inputs, made once per module
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Inputs:
    root: Path
    scene: Path  # tier-1, 640 x 360
    scene_gt: Path
    one_cable: Path
    one_cable_gt: dict[str, Any]
    gray: Path
    deep: Path  # 16-bit colour
    rgba: Path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> Inputs:
    root = tmp_path_factory.mktemp("cli_inputs")
    sc = render_scene(tier_spec(1, width=WIDTH, height=HEIGHT), seed=0)
    scene = write_bgr(root / "scene.png", sc.image)
    (root / "scene.json").write_text(json.dumps(sc.ground_truth), encoding="utf-8")
    one = render_scene(
        tier_spec(
            1, width=WIDTH, height=HEIGHT, n_cables=1, crossings_target=0, tangential_target=0
        ),
        seed=1,
    )
    one_cable = write_bgr(root / "one_cable.png", one.image)
    (root / "one_cable.json").write_text(json.dumps(one.ground_truth), encoding="utf-8")
    gray = write_bgr(root / "gray.png", cv2.cvtColor(sc.image, cv2.COLOR_RGB2GRAY))
    deep = root / "deep.png"
    assert cv2.imwrite(str(deep), cv2.cvtColor(sc.image, cv2.COLOR_RGB2BGR).astype(np.uint16) * 257)
    rgba = write_bgr(
        root / "rgba.png", np.dstack([sc.image, np.full(sc.image.shape[:2], 255, np.uint8)])
    )
    return Inputs(root, scene, root / "scene.json", one_cable, one.ground_truth, gray, deep, rgba)


@pytest.fixture(scope="module")
def scene_run(inputs: Inputs) -> tuple[subprocess.CompletedProcess[str], Path]:
    """``python run.py trace scene.png --out OUT`` on the tier-1 scene, run once."""
    out = inputs.root / "scene_out"
    return run_cli("trace", inputs.scene, "--out", out), out


def trace_in_process(
    capsys: pytest.CaptureFixture[str], image: Path, out: Path, *extra: str
) -> tuple[int, str, str]:
    code = main(["trace", str(image), "--out", str(out), *extra])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# ---------------------------------------------------------------------------------------------
# Bad inputs: non-zero exit, one line on stderr, never a traceback
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BadCase:
    args: tuple[str, ...]  # {d} is the inputs folder
    mention: str  # what the error line must name ({d} expanded)


BAD_CASES: dict[str, BadCase] = {
    "missing_file": BadCase(("trace", "{d}/nowhere.png"), "{d}/nowhere.png"),
    "directory": BadCase(("trace", "{d}/folder.png"), "{d}/folder.png"),
    "zero_byte": BadCase(("trace", "{d}/empty.png"), "{d}/empty.png"),
    "not_an_image": BadCase(("trace", "{d}/text.png"), "{d}/text.png"),
    "truncated_png": BadCase(("trace", "{d}/truncated.png"), "{d}/truncated.png"),
    "tiny_image": BadCase(("trace", "{d}/tiny.png"), "{d}/tiny.png"),
    "starts_three_numbers": BadCase(("trace", "{d}/scene.png", "--starts", "1,2,3"), "1,2,3"),
    "starts_not_numbers": BadCase(("trace", "{d}/scene.png", "--starts", "ab,c"), "ab,c"),
    "starts_no_value": BadCase(("trace", "{d}/scene.png", "--starts"), "--starts"),
    "start_outside": BadCase(("trace", "{d}/scene.png", "--starts", "1000,10"), "outside"),
    "start_just_outside": BadCase(
        ("trace", "{d}/scene.png", "--starts", "100,100", f"100,{HEIGHT}"), "outside"
    ),
    "start_negative": BadCase(("trace", "{d}/scene.png", "--starts=-5,10"), "outside"),
    "start_nan": BadCase(("trace", "{d}/scene.png", "--starts", "nan,10"), "nan"),
    "redraws_too_many": BadCase(("trace", "{d}/scene.png", "--redraws", "99"), "redraws"),
    "redraws_not_a_number": BadCase(("trace", "{d}/scene.png", "--redraws", "two"), "'two'"),
    "config_unknown_key": BadCase(
        ("trace", "{d}/scene.png", "--config", "{d}/typo.yaml"), "step_widht"
    ),
    "config_bad_yaml": BadCase(
        ("trace", "{d}/scene.png", "--config", "{d}/broken.yaml"), "{d}/broken.yaml"
    ),
    "config_missing": BadCase(
        ("trace", "{d}/scene.png", "--config", "{d}/no_such.yaml"), "{d}/no_such.yaml"
    ),
    "score_malformed_traces": BadCase(
        ("score", "{d}/scene.json", "{d}/malformed_traces.json"), "{d}/malformed_traces.json"
    ),
    "score_traces_not_json": BadCase(("score", "{d}/scene.json", "{d}/scene.png"), "{d}/scene.png"),
    "score_missing_gt": BadCase(
        ("score", "{d}/no_scene.json", "{d}/malformed_traces.json"), "{d}/no_scene.json"
    ),
}


@pytest.fixture(scope="module")
def bad_runs(inputs: Inputs) -> dict[str, tuple[subprocess.CompletedProcess[str], Path]]:
    """Every bad case, run once in a subprocess (results shared by the tests below)."""
    d = inputs.root
    (d / "folder.png").mkdir()
    (d / "empty.png").write_bytes(b"")
    (d / "text.png").write_text("not a picture\n" * 50, encoding="utf-8")
    data = inputs.scene.read_bytes()
    (d / "truncated.png").write_bytes(data[: len(data) // 2])
    write_bgr(d / "tiny.png", np.full((40, 40, 3), 128, np.uint8))
    (d / "typo.yaml").write_text("tracer:\n  step_widht: 1.0\n", encoding="utf-8")
    (d / "broken.yaml").write_text("tracer: {step_widths: 1.0\n", encoding="utf-8")
    (d / "malformed_traces.json").write_text(
        json.dumps({"cables": [{"id": 0, "path": [[1.0, 2.0], [3.0]]}]}), encoding="utf-8"
    )
    jobs = {}
    for name, case in BAD_CASES.items():
        args = [a.format(d=d) for a in case.args]
        if args[0] == "trace":
            args += ["--out", str(d / f"out_{name}")]
        jobs[name] = args
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as pool:
        procs = dict(zip(jobs, pool.map(lambda a: run_cli(*a), jobs.values()), strict=True))
    return {name: (procs[name], d / f"out_{name}") for name in jobs}


@pytest.mark.parametrize("name", list(BAD_CASES))
def test_bad_input_fails_cleanly(
    name: str,
    inputs: Inputs,
    bad_runs: dict[str, tuple[subprocess.CompletedProcess[str], Path]],
) -> None:
    proc, out = bad_runs[name]
    assert proc.returncode != 0, f"exit 0 for a bad input; stdout: {proc.stdout!r}"
    assert "Traceback" not in proc.stdout + proc.stderr, proc.stderr
    assert "internal error" not in proc.stderr, proc.stderr  # a user error, not a defect
    assert proc.stderr.strip(), "no explanation on stderr"
    assert BAD_CASES[name].mention.format(d=inputs.root) in proc.stderr, proc.stderr
    assert not (out / "traces.json").exists(), "a failed run left a traces.json behind"


@pytest.mark.parametrize("name", list(BAD_CASES))
def test_bad_input_error_is_one_line(
    name: str, bad_runs: dict[str, tuple[subprocess.CompletedProcess[str], Path]]
) -> None:
    proc, _ = bad_runs[name]
    assert one_line(proc.stderr), f"stderr has several lines:\n{proc.stderr}"


def test_out_is_an_existing_file(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "taken"
    blocker.write_text("x", encoding="utf-8")
    code, _, err = trace_in_process(capsys, inputs.scene, blocker)
    assert code != 0
    assert one_line(err) and str(blocker) in err and "Traceback" not in err


def test_trace_with_redraws_says_which_draw_it_kept(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = trace_in_process(capsys, inputs.scene, tmp_path / "r", "--redraws", "1")
    assert code == 0, err
    assert "redraws: kept" in out and "backward disagreements" in out
    doc = json.loads((tmp_path / "r" / "traces.json").read_text(encoding="utf-8"))
    assert doc["redraws"]["kept"] in (0, 1) and len(doc["redraws"]["untraced_shares"]) == 2
    assert len(doc["redraws"]["backward_disagreements"]) == 2


def test_trace_of_a_coloured_picture_says_how_it_was_seen(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from app.scenes.tint import tint, tint_spec

    scene = render_scene(tint_spec(tier_spec(1, 960, 540)), 4)
    red_on_green = tint(scene.image, scene.ground_truth, (200, 45, 40), (70, 130, 80))
    image = tmp_path / "red.png"
    cv2.imwrite(str(image), cv2.cvtColor(red_on_green, cv2.COLOR_RGB2BGR))
    code, out, err = trace_in_process(capsys, image, tmp_path / "r")
    assert code == 0, err
    assert "a coloured picture, segmented by its brightness and colour" in out.splitlines()[0]
    doc = json.loads((tmp_path / "r" / "traces.json").read_text(encoding="utf-8"))
    assert doc["segmented"] == "brightness and colour"
    code, out, err = trace_in_process(capsys, _write_grey(scene, tmp_path), tmp_path / "g")
    assert code == 0, err
    assert "coloured" not in out.splitlines()[0]
    doc = json.loads((tmp_path / "g" / "traces.json").read_text(encoding="utf-8"))
    assert doc["segmented"] == "as is"


def _write_grey(scene: Any, tmp_path: Path) -> Path:
    path = tmp_path / "grey.png"
    cv2.imwrite(str(path), cv2.cvtColor(scene.image, cv2.COLOR_RGB2BGR))
    return path


# ---------------------------------------------------------------------------------------------
# A real scene
# ---------------------------------------------------------------------------------------------


def test_trace_tier1_scene_exit_0(scene_run: tuple[subprocess.CompletedProcess[str], Path]) -> None:
    proc, _ = scene_run
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    assert "error" not in proc.stderr.lower(), proc.stderr


def test_trace_tier1_scene_traces_json_follows_contract(
    inputs: Inputs, scene_run: tuple[subprocess.CompletedProcess[str], Path]
) -> None:
    proc, out = scene_run
    assert proc.returncode == 0, proc.stderr
    doc = read_traces(out / "traces.json")
    check_traces_document(doc, "scene.png", WIDTH, HEIGHT)
    gt = json.loads(inputs.scene_gt.read_text(encoding="utf-8"))
    assert len(doc["hubs"]) == len(gt["hubs"]), "a tier-1 scene has its hubs found"
    assert doc["cables"], "no cable reported in a scene with cables"
    assert len(doc["connectors"]) >= 2


def test_trace_tier1_scene_writes_overlay_of_image_size(
    scene_run: tuple[subprocess.CompletedProcess[str], Path],
) -> None:
    proc, out = scene_run
    assert proc.returncode == 0, proc.stderr
    overlay = cv2.imread(str(out / "overlay.png"), cv2.IMREAD_COLOR)
    assert overlay is not None, "overlay.png missing or unreadable"
    assert overlay.shape == (HEIGHT, WIDTH, 3)


def test_trace_tier1_scene_summary(
    inputs: Inputs, scene_run: tuple[subprocess.CompletedProcess[str], Path]
) -> None:
    proc, out = scene_run
    doc = read_traces(out / "traces.json")
    assert re.search(rf"cables\D*{len(doc['cables'])}\b", proc.stdout), proc.stdout
    assert re.search(r"\d+(\.\d+)? s per cable", proc.stdout), proc.stdout
    share = 100 * doc["untraced"]["share"]
    assert f"untraced cable {share:.1f}%" in proc.stdout, proc.stdout
    assert str(out / "traces.json") in proc.stdout  # says where the result went


def test_score_prints_percent(
    inputs: Inputs,
    scene_run: tuple[subprocess.CompletedProcess[str], Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, out = scene_run
    assert main(["score", str(inputs.scene_gt), str(out / "traces.json")]) == 0
    text = capsys.readouterr().out
    m = re.search(r"(\d+(?:\.\d+)?)\s*%", text)
    assert m, text
    percent = float(m.group(1))
    assert 0.0 <= percent <= 100.0

    assert main(["score", str(inputs.scene_gt), str(out / "traces.json"), "--json"]) == 0
    score = json.loads(capsys.readouterr().out)
    assert 0.0 <= score["percent_correct"] <= 100.0
    assert score["percent_correct"] == pytest.approx(percent, abs=0.051)  # same number, rounded


def test_score_of_the_truth_itself_is_100(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Traces that are the true centrelines (one forwards, one backwards) score 100%."""
    gt = json.loads(inputs.scene_gt.read_text(encoding="utf-8"))
    paths = [c["path"] if k % 2 == 0 else c["path"][::-1] for k, c in enumerate(gt["cables"])]
    perfect = tmp_path / "perfect.json"
    perfect.write_text(
        json.dumps({"cables": [{"id": k, "path": p} for k, p in enumerate(paths)]}), "utf-8"
    )
    assert main(["score", str(inputs.scene_gt), str(perfect), "--json"]) == 0
    score = json.loads(capsys.readouterr().out)
    assert score["percent_correct"] == pytest.approx(100.0, abs=0.01)
    assert score["cables_fully_correct"] == len(gt["cables"])
    assert score["hallucinated"] == 0

    empty = tmp_path / "nothing.json"
    empty.write_text(json.dumps({"cables": []}), "utf-8")
    assert main(["score", str(inputs.scene_gt), str(empty)]) == 0
    assert re.search(r"\b0(\.0+)?\s*%", capsys.readouterr().out)


def test_score_with_its_two_files_swapped_says_so(
    inputs: Inputs,
    scene_run: tuple[subprocess.CompletedProcess[str], Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, out = scene_run
    assert main(["score", str(out / "traces.json"), str(inputs.scene_gt)]) != 0
    err = capsys.readouterr().err
    assert one_line(err) and "this is a traces.json" in err and "ground truth first" in err


@pytest.mark.parametrize(
    "traces",
    ["[1, 2]", '{"cables": 3}', '{"cables": [{"path": [[0, 0], ["a", 1]]}]}', '{"cables": ['],
    ids=["list", "cables_not_list", "bad_point", "cut_json"],
)
def test_score_malformed_traces_in_process(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str], traces: str
) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(traces, encoding="utf-8")
    code = main(["score", str(inputs.scene_gt), str(bad)])
    err = capsys.readouterr().err
    assert code != 0
    assert one_line(err) and str(bad) in err and "internal error" not in err, err


# ---------------------------------------------------------------------------------------------
# Other pixel formats of the same scene
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["gray", "deep", "rgba"])
def test_other_formats_trace_to_a_valid_result(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str], which: str
) -> None:
    image: Path = getattr(inputs, which)
    code, _, err = trace_in_process(capsys, image, tmp_path)
    assert code == 0, err
    doc = read_traces(tmp_path / "traces.json")
    check_traces_document(doc, image.name, WIDTH, HEIGHT)
    assert doc["cables"], f"no cable found in the {which} version of the scene"
    overlay = cv2.imread(str(tmp_path / "overlay.png"))
    assert overlay is not None and overlay.shape == (HEIGHT, WIDTH, 3)


def test_16bit_and_opaque_rgba_give_the_same_traces_as_8bit(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The 16-bit and the opaque-RGBA files hold exactly the same picture as the 8-bit one."""
    cables = {}
    for image in (inputs.scene, inputs.deep, inputs.rgba):
        out = tmp_path / image.stem
        code, _, err = trace_in_process(capsys, image, out)
        assert code == 0, err
        cables[image.stem] = read_traces(out / "traces.json")["cables"]
    assert cables["deep"] == cables["scene"]
    assert cables["rgba"] == cables["scene"]


# ---------------------------------------------------------------------------------------------
# Pictures without cables: an empty but valid answer
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("level", [0, 128, 255])
def test_uniform_image_gives_empty_result(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], level: int
) -> None:
    image = write_bgr(tmp_path / "flat.png", np.full((HEIGHT, WIDTH, 3), level, np.uint8))
    code, out, err = trace_in_process(capsys, image, tmp_path / "out")
    assert code == 0, err
    doc = read_traces(tmp_path / "out" / "traces.json")
    check_traces_document(doc, "flat.png", WIDTH, HEIGHT)
    assert_no_cables(doc)
    assert "Traceback" not in out + err


@pytest.mark.parametrize("kind", ["uniform_noise", "gaussian_noise"])
def test_noise_image_gives_empty_result(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str
) -> None:
    rng = np.random.default_rng(3)
    if kind == "uniform_noise":
        img = rng.integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    else:
        img = np.clip(rng.normal(110, 6, (HEIGHT, WIDTH, 3)), 0, 255).astype(np.uint8)
    image = write_bgr(tmp_path / "noise.png", img)
    code, _, err = trace_in_process(capsys, image, tmp_path / "out")
    assert code == 0, err
    doc = read_traces(tmp_path / "out" / "traces.json")
    check_traces_document(doc, "noise.png", WIDTH, HEIGHT)
    assert_no_cables(doc)


def test_uniform_image_subprocess_is_quiet(tmp_path: Path) -> None:
    image = write_bgr(tmp_path / "grey.png", np.full((HEIGHT, WIDTH, 3), 128, np.uint8))
    proc = run_cli("trace", image, "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    assert "error" not in proc.stderr.lower()
    assert_no_cables(read_traces(tmp_path / "out" / "traces.json"))


# ---------------------------------------------------------------------------------------------
# --starts, --debug
# ---------------------------------------------------------------------------------------------


def test_starts_at_the_true_connectors_of_a_one_cable_scene(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    gt = inputs.one_cable_gt
    (a, b) = gt["cables"][0]["connectors"]
    starts = [f"{a[0]},{a[1]}", f"{b[0]},{b[1]}"]
    code, _, err = trace_in_process(capsys, inputs.one_cable, tmp_path, "--starts", *starts)
    assert code == 0, err
    doc = read_traces(tmp_path / "traces.json")
    check_traces_document(doc, "one_cable.png", WIDTH, HEIGHT)
    # The connectors are the given points, in the given order, and no others.
    xys = [c["xy"] for c in doc["connectors"]]
    assert len(xys) == 2
    assert np.allclose(xys, [a, b], atol=0.01), xys
    assert doc["cables"]
    for cab in doc["cables"]:
        assert math.dist(cab["path"][0], (a, b)[cab["connectors"][0]]) <= 1.0
    # The one cable is traced from one given point to the other, and reported once.
    assert len(doc["cables"]) == 1, doc["cables"]
    cab = doc["cables"][0]
    assert cab["resolved"] and sorted(cab["connectors"]) == [0, 1]
    end = (a, b)[cab["connectors"][1]]
    assert math.dist(cab["path"][-1], end) <= 3 * gt["cable_width_px"] + 2

    gt_file = inputs.root / "one_cable.json"
    assert main(["score", str(gt_file), str(tmp_path / "traces.json"), "--json"]) == 0
    score = json.loads(capsys.readouterr().out)
    assert score["percent_correct"] >= 95.0, score
    assert score["pairs_correct"] == 1


def test_start_off_every_cable_is_reported_not_crashed(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = trace_in_process(capsys, inputs.one_cable, tmp_path, "--starts", "3,3")
    assert code == 0, err
    doc = read_traces(tmp_path / "traces.json")
    check_traces_document(doc, "one_cable.png", WIDTH, HEIGHT)
    for cab in doc["cables"]:
        assert not cab["resolved"]


def test_bare_debug_flag_writes_into_out_debug(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = trace_in_process(capsys, inputs.scene, tmp_path, "--debug")
    assert code == 0, err
    mask = cv2.imread(str(tmp_path / "debug" / "mask.png"), cv2.IMREAD_GRAYSCALE)
    assert mask is not None, "--debug wrote no OUT/debug/mask.png"


def test_debug_dir_writes_a_binary_mask(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dbg = tmp_path / "dbg"
    code, _, err = trace_in_process(capsys, inputs.scene, tmp_path / "out", "--debug", str(dbg))
    assert code == 0, err
    mask = cv2.imread(str(dbg / "mask.png"), cv2.IMREAD_GRAYSCALE)
    assert mask is not None, "--debug DIR wrote no DIR/mask.png"
    assert set(np.unique(mask).tolist()) <= {0, 255}
    assert (mask == 255).any(), "the cable mask of a scene with cables is empty"


def test_debug_writes_the_distance_transform_and_ridges_at_the_image_size(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dbg = tmp_path / "dbg"
    code, _, err = trace_in_process(capsys, inputs.scene, tmp_path / "out", "--debug", str(dbg))
    assert code == 0, err
    h, w = cv2.imread(str(inputs.scene)).shape[:2]
    cdt = cv2.imread(str(dbg / "cdt.png"))
    ridges = cv2.imread(str(dbg / "ridges.png"), cv2.IMREAD_GRAYSCALE)
    mask = cv2.imread(str(dbg / "mask.png"), cv2.IMREAD_GRAYSCALE)
    assert cdt is not None and cdt.shape[:2] == (h, w)
    assert ridges is not None and ridges.shape == (h, w)
    assert set(np.unique(ridges).tolist()) <= {0, 255} and (ridges == 255).any()
    # Ridges run between cables, never along them.
    on_cable = cv2.resize(mask, (w, h), interpolation=cv2.INTER_NEAREST) == 255
    assert (on_cable & (ridges == 255)).sum() < 0.02 * (ridges == 255).sum()


def test_ridges_flag_draws_the_ridges_on_the_overlay(
    inputs: Inputs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = trace_in_process(capsys, inputs.scene, tmp_path / "plain")
    assert code == 0, err
    code, _, err = trace_in_process(capsys, inputs.scene, tmp_path / "ridges", "--ridges")
    assert code == 0, err
    plain = cv2.imread(str(tmp_path / "plain" / "overlay.png")).astype(int)
    ridged = cv2.imread(str(tmp_path / "ridges" / "overlay.png")).astype(int)
    changed = np.abs(plain - ridged).sum(axis=2) > 0
    assert changed.mean() > 0.01


def test_help_lists_the_subcommands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    for sub in ("trace", "score", "scene", "bench-perception"):
        assert sub in text


def test_bench_robot_prints_ik_and_planning_times(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench-robot", "--n", "5", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    assert "| ik cold success fraction | 100.0% |" in out
    for row in ("ik cold median", "ik warm median", "fk median", "line move plan median"):
        assert f"| {row} | " in out and " ms |" in out


def test_bench_robot_refuses_a_bad_count_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench-robot", "--n", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--n" in err


def test_reach_prints_the_far_edge_and_a_footprint_for_robot_yaml(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["reach", "--y-step", "0.25", "--step", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "| distance from the midline, m | far edge reached, m |" in out
    rows = [line for line in out.splitlines() if line.startswith("| 0.")]
    assert [row.split(" | ")[0] for row in rows] == ["| 0.00", "| 0.25", "| 0.50"]
    # the reach runs on past the shipped footprint's far edge on every row
    for row in rows:
        reached, footprint = (float(v) for v in row.strip("| ").split(" | ")[1:])
        assert reached >= footprint
    corners = yaml.safe_load(out[out.index("  footprint_xy_m:") :])["footprint_xy_m"]
    assert corners[0] == [0.15, -0.5] and corners[-1] == [0.15, 0.5]
    check_footprint(tuple(tuple(c) for c in corners), "the printed footprint")


def test_reach_refuses_a_bad_step_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reach", "--step", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--step must be positive" in err


def test_scene_in_the_simulated_cell_writes_image_truth_and_check_picture(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from app.evaluation.ground_truth import load_ground_truth

    assert main(["scene", "--tier", "1", "--seed", "3", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "sim tier 1 seed 3: 2 cables" in out
    image = cv2.imread(str(tmp_path / "sim_tier1_seed3.png"))
    truth = cv2.imread(str(tmp_path / "sim_tier1_seed3_truth.png"))
    assert image is not None and image.shape == (1080, 1920, 3) and truth.shape == image.shape
    gt = load_ground_truth(tmp_path / "sim_tier1_seed3.json")
    assert len(gt.cables) == 2 and gt.tier == 1
    # The check picture differs from the image along the true paths (they are drawn on it).
    diff = np.abs(truth.astype(int) - image.astype(int)).sum(axis=2)
    x, y = np.round(gt.cables[0].path[len(gt.cables[0].path) // 2]).astype(int)
    assert diff[y, x] > 0


def test_scene_synthetic_renderer_and_its_option_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["scene", "--renderer", "synthetic", "--tier", "2", "--seed", "1", "--out"]
    assert main([*args, str(tmp_path)]) == 0
    assert (tmp_path / "synthetic_tier2_seed1.json").is_file()
    capsys.readouterr()
    assert main(["scene", "--renderer", "synthetic", "--clutter", "foreground"]) == 2
    assert main(["scene", "--width", "1000", "--height", "1000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("error: ") for line in err)


def test_scene_draws_a_cluttered_table_and_trace_names_the_mask_it_used(tmp_path: Path) -> None:
    args = ("--renderer", "synthetic", "--tier", "1", "--seed", "3", "--width", "640")
    plain, out = tmp_path / "plain", tmp_path / "cluttered"
    assert main(["scene", *args, "--height", "360", "--out", str(plain)]) == 0
    assert (
        main(["scene", *args, "--height", "360", "--backdrop", "cluttered", "--out", str(out)]) == 0
    )
    (image,) = [p for p in out.glob("*.png") if not p.stem.endswith("_truth")]
    same_truth = json.loads((plain / image.with_suffix(".json").name).read_text())
    assert json.loads(image.with_suffix(".json").read_text()) == same_truth  # same cables
    assert not np.array_equal(cv2.imread(str(image)), cv2.imread(str(plain / image.name)))
    proc = run_cli("trace", image, "--out", tmp_path / "tr", "--segmenter", "learned", "--debug")
    assert proc.returncode == 0, proc.stderr
    assert "(learned mask)" in proc.stdout
    prob = cv2.imread(str(tmp_path / "tr" / "debug" / "probability.png"), cv2.IMREAD_GRAYSCALE)
    assert prob is not None and prob.shape == (360, 640)


def test_scene_refuses_a_backdrop_for_the_simulated_cell(capsys: pytest.CaptureFixture) -> None:
    assert main(["scene", "--renderer", "sim", "--backdrop", "cluttered"]) == 2
    assert "synthetic renderer" in capsys.readouterr().err


def test_scene_draws_flat_cables_with_the_same_truth(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    args = ("scene", "--renderer", "synthetic", "--tier", "1", "--seed", "3", "--width", "640")
    args += ("--height", "360")
    tube, flat = tmp_path / "tube", tmp_path / "flat"
    assert main([*args, "--out", str(tube)]) == 0
    assert main([*args, "--rim", "0", "--shading", "0", "--out", str(flat)]) == 0
    (image,) = [p for p in flat.glob("*.png") if not p.stem.endswith("_truth")]
    truth = json.loads(image.with_suffix(".json").read_text())
    assert truth == json.loads((tube / image.with_suffix(".json").name).read_text())
    assert not np.array_equal(cv2.imread(str(image)), cv2.imread(str(tube / image.name)))
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main([*args, "--rim", "1.5"])
    assert "--rim: must be a number from 0 to 1" in capsys.readouterr().err
    assert main(["scene", "--renderer", "sim", "--shading", "0.5"]) == 2
    assert main(["bench-perception", "--renderer", "sim", "--rim", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("synthetic renderer" in line for line in err)
