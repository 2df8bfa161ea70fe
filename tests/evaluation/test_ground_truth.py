"""Loading §2 scene ground truth and §1 predicted paths: valid files, foreign samples, bad files."""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path

import numpy as np
import pytest

from app.errors import GroundTruthError
from app.evaluation.ground_truth import (
    SceneGroundTruth,
    load_ground_truth,
    load_predicted_paths,
)


def _samples_dir() -> Path | None:
    """The foreign sample scenes: $TRACE_SAMPLES_DIR, ./shared/samples or ../shared/samples."""
    repo = Path(__file__).resolve().parents[2]
    candidates = [repo / "shared" / "samples", repo.parent / "shared" / "samples"]
    if os.environ.get("TRACE_SAMPLES_DIR"):
        candidates.insert(0, Path(os.environ["TRACE_SAMPLES_DIR"]))
    return next((c for c in candidates if any(c.glob("*.json"))), None)


SAMPLES = _samples_dir()
SAMPLE_FILES = sorted(SAMPLES.glob("*.json")) if SAMPLES else []


def valid_scene() -> dict:
    """A small, valid §2 document."""
    return {
        "width": 640,
        "height": 480,
        "px_per_cm": 20.0,
        "cable_width_px": 8,
        "cables": [
            {
                "id": 0,
                "path": [[10.0, 10.0], [12.0, 10.0], [14.0, 10.0]],
                "connectors": [[10.0, 10.0], [14.0, 10.0]],
                "length_px": 4.0,
            },
            {
                "id": 1,
                "path": [[10.0, 50.0], [10.0, 52.0]],
                "connectors": [[10.0, 50.0], [10.0, 52.0]],
                "length_px": 2.0,
            },
        ],
        "hubs": [[0, 0, 5, 5]],
        "objects": [{"kind": "box", "polygon": [[1, 1], [2, 2], [3, 1]]}],
        "crossings": 3,
        "tangential_crossings": 1,
        "tier": 2,
        "seed": 7,
    }


def write_json(path: Path, data: object) -> Path:
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_valid_scene_loads_with_types(tmp_path: Path) -> None:
    gt = load_ground_truth(write_json(tmp_path / "scene.json", valid_scene()))
    assert (gt.width, gt.height) == (640, 480)
    assert gt.px_per_cm == pytest.approx(20.0)
    assert isinstance(gt.cable_width_px, float) and gt.cable_width_px == 8.0
    assert [c.id for c in gt.cables] == [0, 1]
    assert gt.cables[0].path.shape == (3, 2) and gt.cables[0].path.dtype == float
    np.testing.assert_allclose(gt.cables[0].path[-1], [14.0, 10.0])
    assert gt.cables[0].connectors == ((10.0, 10.0), (14.0, 10.0))
    assert gt.cables[1].length_px == pytest.approx(2.0)
    assert gt.hubs == ((0.0, 0.0, 5.0, 5.0),)
    assert (gt.crossings, gt.tangential_crossings, gt.tier, gt.seed) == (3, 1, 2, 7)


def test_true_path_is_read_only(tmp_path: Path) -> None:
    gt = load_ground_truth(write_json(tmp_path / "scene.json", valid_scene()))
    with pytest.raises(ValueError):
        gt.cables[0].path[0, 0] = 99.0


@pytest.mark.parametrize("tier", [None, "absent"])
def test_tier_and_seed_may_be_null_or_absent(tier: object) -> None:
    d = valid_scene()
    if tier == "absent":
        del d["tier"], d["seed"]
    else:
        d["tier"] = d["seed"] = None
    gt = SceneGroundTruth.from_dict(d)
    assert gt.tier is None and gt.seed is None


def test_unknown_fields_are_ignored() -> None:
    d = valid_scene()
    d["crossing_points"] = [{"xy": [1, 2], "angle_deg": 30.0, "cables": [0, 1]}]
    d["tangential_made"] = 4
    d["cables"][0]["colour"] = "white"
    assert len(SceneGroundTruth.from_dict(d).cables) == 2


def test_scene_without_cables_is_valid() -> None:
    d = valid_scene()
    d["cables"] = []
    assert SceneGroundTruth.from_dict(d).cables == ()


def _drop(key_path: tuple) -> dict:
    d = valid_scene()
    target = d
    for key in key_path[:-1]:
        target = target[key]
    del target[key_path[-1]]
    return d


def _set(key_path: tuple, value: object) -> dict:
    d = valid_scene()
    target = d
    for key in key_path[:-1]:
        target = target[key]
    target[key_path[-1]] = value
    return d


BAD_SCENES = [
    ("missing px_per_cm", _drop(("px_per_cm",)), "px_per_cm"),
    ("missing cables", _drop(("cables",)), "cables"),
    ("missing hubs", _drop(("hubs",)), "hubs"),
    ("missing crossings", _drop(("crossings",)), "crossings"),
    ("missing cable path", _drop(("cables", 1, "path")), "cables[1].path"),
    ("missing cable id", _drop(("cables", 0, "id")), "cables[0].id"),
    ("missing length", _drop(("cables", 0, "length_px")), "cables[0].length_px"),
    ("width as string", _set(("width",), "640"), "width"),
    ("width as bool", _set(("width",), True), "width"),
    ("width fractional", _set(("width",), 640.5), "width"),
    ("negative px_per_cm", _set(("px_per_cm",), -1.0), "px_per_cm"),
    ("zero cable width", _set(("cable_width_px",), 0), "cable_width_px"),
    ("cables not a list", _set(("cables",), {"0": {}}), "cables"),
    ("cable not an object", _set(("cables", 0), [1, 2]), "cables[0]"),
    ("id as string", _set(("cables", 0, "id"), "0"), "cables[0].id"),
    ("short point", _set(("cables", 0, "path", 1), [12.0]), "cables[0].path[1]"),
    ("string coordinate", _set(("cables", 0, "path", 0), ["a", 1]), "cables[0].path[0]"),
    ("one-point path", _set(("cables", 0, "path"), [[1.0, 2.0]]), "cables[0].path"),
    ("zero-length path", _set(("cables", 0, "path"), [[1.0, 2.0]] * 3), "cables[0].path"),
    ("one connector", _set(("cables", 0, "connectors"), [[1, 2]]), "cables[0].connectors"),
    ("bad connector", _set(("cables", 0, "connectors", 1), [1]), "cables[0].connectors[1]"),
    ("negative length", _set(("cables", 0, "length_px"), -3), "cables[0].length_px"),
    ("duplicate id", _set(("cables", 1, "id"), 0), "id 0"),
    ("hub of three", _set(("hubs", 0), [1, 2, 3]), "hubs[0]"),
    ("tier as string", _set(("tier",), "4"), "tier"),
    ("negative crossings", _set(("crossings",), -1), "crossings"),
]


@pytest.mark.parametrize(("case", "doc", "field"), BAD_SCENES, ids=[c[0] for c in BAD_SCENES])
def test_bad_scene_names_file_and_field(tmp_path: Path, case: str, doc: dict, field: str) -> None:
    path = write_json(tmp_path / "bad_scene.json", doc)
    with pytest.raises(GroundTruthError) as info:
        load_ground_truth(path)
    message = str(info.value)
    assert str(path) in message
    assert field in message
    assert "\n" not in message


def test_nan_length_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "nan.json"
    text = json.dumps(_set(("cables", 0, "length_px"), 1.0)).replace(
        '"length_px": 1.0', '"length_px": NaN', 1
    )
    path.write_text(text, encoding="utf-8")
    with pytest.raises(GroundTruthError, match=r"cables\[0\]\.length_px"):
        load_ground_truth(path)


def test_top_level_list_is_rejected(tmp_path: Path) -> None:
    path = write_json(tmp_path / "list.json", [valid_scene()])
    with pytest.raises(GroundTruthError, match=r"list\.json"):
        load_ground_truth(path)


def test_not_json(tmp_path: Path) -> None:
    path = tmp_path / "scene.json"
    path.write_text("{width: 640,", encoding="utf-8")
    with pytest.raises(GroundTruthError, match="not valid JSON") as info:
        load_ground_truth(path)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nowhere" / "scene.json"
    with pytest.raises(GroundTruthError, match="no such file") as info:
        load_ground_truth(path)
    assert str(path) in str(info.value)


def test_directory_instead_of_file(tmp_path: Path) -> None:
    with pytest.raises(GroundTruthError, match="directory"):
        load_ground_truth(tmp_path)


def test_from_dict_names_its_source() -> None:
    with pytest.raises(GroundTruthError, match="<dict>: missing required field 'width'"):
        SceneGroundTruth.from_dict(_drop(("width",)))
    with pytest.raises(GroundTruthError, match="my-scene"):
        SceneGroundTruth.from_dict(_drop(("width",)), source="my-scene")


def test_mismatched_length_only_warns(caplog: pytest.LogCaptureFixture) -> None:
    gt = SceneGroundTruth.from_dict(_set(("cables", 0, "length_px"), 400.0))
    assert gt.cables[0].length_px == 400.0
    assert "length_px" in caplog.text


# ---- foreign samples -------------------------------------------------------------------------


@pytest.mark.skipif(not SAMPLE_FILES, reason="foreign sample scenes not found")
def test_all_four_samples_are_present() -> None:
    assert len(SAMPLE_FILES) == 4


@pytest.mark.skipif(not SAMPLE_FILES, reason="foreign sample scenes not found")
@pytest.mark.parametrize("index", range(4))
def test_foreign_sample_loads(index: int) -> None:
    path = SAMPLE_FILES[index]
    raw = json.loads(path.read_text(encoding="utf-8"))
    gt = load_ground_truth(path)
    assert (gt.width, gt.height) == (raw["width"], raw["height"])
    assert gt.tier == raw["tier"] and gt.seed == raw.get("seed")
    assert len(gt.cables) == len(raw["cables"]) >= 2
    assert gt.crossings == raw["crossings"]
    for cable, raw_cable in zip(gt.cables, raw["cables"], strict=True):
        assert cable.path.shape == (len(raw_cable["path"]), 2)
        arc = np.linalg.norm(np.diff(cable.path, axis=0), axis=1).sum()
        assert arc == pytest.approx(cable.length_px, rel=1e-3)
        np.testing.assert_allclose(cable.path[0], cable.connectors[0], atol=1.0)
        np.testing.assert_allclose(cable.path[-1], cable.connectors[1], atol=1.0)


# ---- predicted paths (§1 traces.json) --------------------------------------------------------


def valid_traces() -> dict:
    return {
        "image": "scene.png",
        "width": 640,
        "height": 480,
        "connectors": [{"id": 0, "xy": [10.0, 10.0], "hub": 0, "score": 0.9}],
        "cables": [
            {"id": 0, "connectors": [0, 1], "resolved": True, "path": [[1, 2], [3, 4], [5, 6]]},
            {"id": 1, "connectors": [2, None], "resolved": False, "path": [[7.5, 8.5]]},
            {"id": 2, "connectors": [3, None], "resolved": False, "path": []},
        ],
        "version": "x",
    }


def test_predicted_paths_load(tmp_path: Path) -> None:
    paths = load_predicted_paths(write_json(tmp_path / "traces.json", valid_traces()))
    assert [p.shape for p in paths] == [(3, 2), (1, 2), (0, 2)]
    np.testing.assert_allclose(paths[0], [[1, 2], [3, 4], [5, 6]])
    np.testing.assert_allclose(paths[1], [[7.5, 8.5]])


def _bad_traces(mutate: str) -> dict:
    d = valid_traces()
    if mutate == "no cables":
        del d["cables"]
    elif mutate == "no path":
        del d["cables"][1]["path"]
    elif mutate == "path not list":
        d["cables"][0]["path"] = "1,2"
    elif mutate == "bad point":
        d["cables"][0]["path"][2] = [5, "6"]
    elif mutate == "cable not object":
        d["cables"][0] = 3
    elif mutate == "cables not list":
        d["cables"] = {}
    return d


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        ("no cables", "cables"),
        ("no path", "cables[1].path"),
        ("path not list", "cables[0].path"),
        ("bad point", "cables[0].path[2]"),
        ("cable not object", "cables[0]"),
        ("cables not list", "cables"),
    ],
)
def test_bad_traces_name_file_and_field(tmp_path: Path, mutate: str, field: str) -> None:
    path = write_json(tmp_path / "traces.json", _bad_traces(mutate))
    with pytest.raises(GroundTruthError) as info:
        load_predicted_paths(path)
    assert str(path) in str(info.value)
    assert field in str(info.value)


def test_traces_not_json_or_missing(tmp_path: Path) -> None:
    bad = tmp_path / "traces.json"
    bad.write_text("not json", encoding="utf-8")
    with pytest.raises(GroundTruthError, match="not valid JSON"):
        load_predicted_paths(bad)
    with pytest.raises(GroundTruthError, match="no such file"):
        load_predicted_paths(tmp_path / "absent.json")


def test_copy_of_valid_scene_is_untouched() -> None:
    """Validation does not mutate its input."""
    d = valid_scene()
    before = copy.deepcopy(d)
    SceneGroundTruth.from_dict(d)
    assert d == before
