"""Loading and validating the perception config (app/config.py, robot_config/perception.yaml).

A user's --config file overrides only the keys it names; anything the loader cannot be sure of
(unknown keys, wrong types, out-of-range values, broken YAML, missing sections) is refused with
a ConfigError whose one-line message names the file and the key.
"""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from pathlib import Path
from typing import Any

import pytest
import yaml

import app.config as config_module
from app.config import (
    DEFAULT_PERCEPTION_CONFIG,
    HubConfig,
    PerceptionConfig,
    SegmentationConfig,
    TracerConfig,
    load_perception_config,
)
from app.errors import ConfigError, TraceError

# Every section of the config, read from the dataclass itself so that new ones are covered.
SECTIONS: dict[str, type] = typing.get_type_hints(PerceptionConfig)
assert {SegmentationConfig, HubConfig, TracerConfig} <= set(SECTIONS.values())


def all_fields() -> list[tuple[str, dataclasses.Field]]:
    """Every numeric field (each has an allowed range); switches are tested on their own."""
    return [
        (sec, f)
        for sec, cls in SECTIONS.items()
        for f in dataclasses.fields(cls)
        if "range" in f.metadata
    ]


def switch_fields() -> list[tuple[str, dataclasses.Field]]:
    return [
        (sec, f)
        for sec, cls in SECTIONS.items()
        for f in dataclasses.fields(cls)
        if "range" not in f.metadata and f.type in ("bool", bool)
    ]


def field_ids() -> list[str]:
    return [f"{sec}.{f.name}" for sec, f in all_fields()]


def field_of(sec: str, name: str) -> dataclasses.Field:
    return next(f for f in dataclasses.fields(SECTIONS[sec]) if f.name == name)


def int_field() -> tuple[str, str]:
    """Some integer-typed key (section, name)."""
    for sec, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            if f.type in (int, "int"):
                return sec, f.name
    raise AssertionError("the config has no integer field")


def user_file(tmp_path: Path, text: str, name: str = "mine.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def refused(path: Path | str | None, *words: str) -> str:
    """load_perception_config(path) raises a one-line ConfigError naming ``words``."""
    with pytest.raises(ConfigError) as info:
        load_perception_config(path)
    msg = str(info.value)
    assert "\n" not in msg, msg
    for word in words:
        assert word in msg, msg
    assert isinstance(info.value, TraceError)  # the CLI's one-line error path
    return msg


@pytest.fixture(scope="module")
def default() -> PerceptionConfig:
    return load_perception_config()


@pytest.fixture(scope="module")
def shipped_yaml() -> dict[str, Any]:
    return yaml.safe_load(DEFAULT_PERCEPTION_CONFIG.read_text(encoding="utf-8"))


# ---------------------------------------------------------------------------------------------
# The shipped file
# ---------------------------------------------------------------------------------------------


def test_shipped_config_loads_with_its_values(
    default: PerceptionConfig, shipped_yaml: dict[str, Any]
) -> None:
    assert isinstance(default, PerceptionConfig)
    assert set(shipped_yaml) == set(SECTIONS)
    for sec, f in all_fields():
        value = getattr(getattr(default, sec), f.name)
        assert value == shipped_yaml[sec][f.name], f"{sec}.{f.name}"
        assert type(value) is (int if f.type in (int, "int") else float), f"{sec}.{f.name}"
        lo, hi = f.metadata["range"]
        assert lo <= value <= hi, f"{sec}.{f.name}={value} outside its own range"


def test_shipped_config_comments_state_the_real_ranges() -> None:
    """Each key's comment in perception.yaml ends with [lo..hi]: it must be the range enforced."""
    lines = DEFAULT_PERCEPTION_CONFIG.read_text(encoding="utf-8").splitlines()
    documented: dict[str, tuple[float, float]] = {}
    section = None
    for prev, line in zip(["", *lines], lines, strict=False):
        if re.match(r"^\w+:\s*$", line):
            section = line.rstrip(":").strip()
        m = re.match(r"^\s+(\w+):", line)
        r = re.search(r"\[([-\d.e]+)\.\.([-\d.e]+)\]\s*$", prev)
        if section and m and r:
            documented[f"{section}.{m.group(1)}"] = (float(r.group(1)), float(r.group(2)))
    for sec, f in all_fields():
        key = f"{sec}.{f.name}"
        assert key in documented, f"{key} has no [lo..hi] comment in {DEFAULT_PERCEPTION_CONFIG}"
        assert documented[key] == pytest.approx(f.metadata["range"]), key


def test_config_is_frozen(default: PerceptionConfig) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        default.tracer.step_widths = 2.0  # type: ignore[misc]


# ---------------------------------------------------------------------------------------------
# Partial overrides
# ---------------------------------------------------------------------------------------------


def test_partial_override_changes_only_that_key(tmp_path: Path, default: PerceptionConfig) -> None:
    sec, name = int_field()
    lo, hi = field_of(sec, name).metadata["range"]
    new = int(hi) if getattr(getattr(default, sec), name) != int(hi) else int(lo)
    cfg = load_perception_config(user_file(tmp_path, f"{sec}:\n  {name}: {new}\n"))
    assert getattr(getattr(cfg, sec), name) == new
    expected = dataclasses.replace(getattr(default, sec), **{name: new})
    assert getattr(cfg, sec) == expected
    for other in SECTIONS:
        if other != sec:
            assert getattr(cfg, other) == getattr(default, other)


def test_override_of_a_float_key(tmp_path: Path, default: PerceptionConfig) -> None:
    cfg = load_perception_config(user_file(tmp_path, "tracer:\n  step_widths: 1\n"))
    assert cfg.tracer.step_widths == 1.0 and isinstance(cfg.tracer.step_widths, float)
    assert cfg.tracer == dataclasses.replace(default.tracer, step_widths=1.0)
    assert cfg.segmentation == default.segmentation and cfg.hubs == default.hubs


def test_overrides_in_several_sections(tmp_path: Path, default: PerceptionConfig) -> None:
    text = "segmentation:\n  denoise_sigma_widths: 0.0\ntracer:\n  max_turn_deg: 30\n"
    cfg = load_perception_config(user_file(tmp_path, text))
    assert cfg.segmentation.denoise_sigma_widths == 0.0
    assert cfg.tracer.max_turn_deg == 30.0
    assert cfg.hubs == default.hubs
    assert cfg.tracer.n_headings == default.tracer.n_headings


@pytest.mark.parametrize("text", ["", "# nothing to change\n", "---\n"])
def test_empty_user_file_means_the_defaults(
    tmp_path: Path, default: PerceptionConfig, text: str
) -> None:
    assert load_perception_config(user_file(tmp_path, text)) == default


def test_override_leaves_the_defaults_alone(tmp_path: Path, default: PerceptionConfig) -> None:
    before = DEFAULT_PERCEPTION_CONFIG.read_bytes()
    load_perception_config(user_file(tmp_path, "tracer:\n  step_widths: 2.5\n"))
    assert DEFAULT_PERCEPTION_CONFIG.read_bytes() == before
    assert load_perception_config() == default  # no state carried over from the override


def test_range_bounds_are_inclusive(tmp_path: Path) -> None:
    for sec, f in all_fields():
        lo, hi = f.metadata["range"]
        for v in (lo, hi):
            text = f"{sec}:\n  {f.name}: {int(v) if f.type in (int, 'int') else float(v)}\n"
            cfg = load_perception_config(user_file(tmp_path, text))
            assert getattr(getattr(cfg, sec), f.name) == v


# ---------------------------------------------------------------------------------------------
# Refusals
# ---------------------------------------------------------------------------------------------


def test_unknown_key_refused(tmp_path: Path) -> None:
    p = user_file(tmp_path, "tracer:\n  step_widht: 1.0\n")  # a typo must not pass silently
    refused(p, str(p), "step_widht")


def test_unknown_section_refused(tmp_path: Path) -> None:
    p = user_file(tmp_path, "tracers:\n  step_widths: 1.0\n")
    refused(p, str(p), "tracers")


@pytest.mark.parametrize(
    ("sec", "name", "value"),
    [
        ("tracer", "step_widths", '"fast"'),  # string for a number
        ("tracer", "step_widths", '"0.8"'),  # a quoted number is still a string
        ("tracer", "step_widths", "true"),  # bool for a float
        ("tracer", "step_widths", "yes"),  # YAML 1.1 bool
        ("tracer", "step_widths", "[1, 2]"),
        ("tracer", "step_widths", "{a: 1}"),
        ("tracer", "step_widths", "null"),
    ],
)
def test_wrong_type_for_a_number_refused(tmp_path: Path, sec: str, name: str, value: str) -> None:
    p = user_file(tmp_path, f"{sec}:\n  {name}: {value}\n")
    refused(p, str(p), name)


@pytest.mark.parametrize("value", ["true", "false", "17.0", "17.5", '"17"'])
def test_wrong_type_for_an_integer_refused(tmp_path: Path, value: str) -> None:
    sec, name = int_field()
    p = user_file(tmp_path, f"{sec}:\n  {name}: {value}\n")
    refused(p, str(p), name)


@pytest.mark.parametrize(("sec", "f"), all_fields(), ids=field_ids())
def test_out_of_range_refused_for_every_key(tmp_path: Path, sec: str, f: dataclasses.Field) -> None:
    lo, hi = f.metadata["range"]
    is_int = f.type in (int, "int")
    for v in (lo - 1, hi + 1) if is_int else (lo - 0.01 * max(1.0, abs(lo)), hi * 1.01 + 0.01):
        p = user_file(tmp_path, f"{sec}:\n  {f.name}: {int(v) if is_int else v!r}\n")
        msg = refused(p, str(p), f.name)
        assert "range" in msg


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_non_finite_number_refused(tmp_path: Path, value: str) -> None:
    p = user_file(tmp_path, f"tracer:\n  step_widths: {value}\n")
    refused(p, str(p), "step_widths")


@pytest.mark.parametrize(
    "text",
    ["- 1\n- 2\n", "42\n", "just a sentence\n", "true\n"],
    ids=["list", "int", "str", "bool"],
)
def test_non_mapping_yaml_refused(tmp_path: Path, text: str) -> None:
    p = user_file(tmp_path, text)
    refused(p, str(p), "mapping")


@pytest.mark.parametrize("value", ["5", "[1, 2]", '"fast"'])
def test_section_that_is_not_a_mapping_refused(tmp_path: Path, value: str) -> None:
    p = user_file(tmp_path, f"tracer: {value}\n")
    refused(p, str(p), "tracer")


@pytest.mark.parametrize(
    "text",
    [
        "tracer: {step_widths: 1.0\n",  # unclosed flow mapping
        "tracer:\n  step_widths: 1.0\n bad_indent: 2\n",
        "tracer:\n\tstep_widths: 1.0\n",  # tab indentation
        "tracer: [\n",
        'tracer:\n  step_widths: "unterminated\n',
    ],
)
def test_invalid_yaml_refused(tmp_path: Path, text: str) -> None:
    p = user_file(tmp_path, text)
    refused(p, str(p), "YAML")


def test_not_utf8_refused(tmp_path: Path) -> None:
    p = tmp_path / "latin1.yaml"
    p.write_bytes(b"tracer:\n  step_widths: 1.0  # \xe9t\xe9\n\xff\xfe\n")
    refused(p, str(p))


def test_missing_file_refused(tmp_path: Path) -> None:
    p = tmp_path / "nowhere.yaml"
    refused(p, str(p), "not found")


def test_directory_refused(tmp_path: Path) -> None:
    refused(tmp_path, str(tmp_path))


def test_emptied_section_in_user_file_refused(tmp_path: Path) -> None:
    """``tracer:`` with nothing under it is null: the tracer section would be missing."""
    p = user_file(tmp_path, "tracer:\n")
    refused(p, "tracer")


def test_missing_section_in_the_base_file_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, shipped_yaml: dict[str, Any]
) -> None:
    base = {k: v for k, v in shipped_yaml.items() if k != "tracer"}
    p = user_file(tmp_path, yaml.safe_dump(base), name="perception.yaml")
    monkeypatch.setattr(config_module, "DEFAULT_PERCEPTION_CONFIG", p)
    refused(None, "tracer")


def test_missing_key_in_the_base_file_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, shipped_yaml: dict[str, Any]
) -> None:
    base = {k: dict(v) for k, v in shipped_yaml.items()}
    del base["tracer"]["step_widths"]
    p = user_file(tmp_path, yaml.safe_dump(base), name="perception.yaml")
    monkeypatch.setattr(config_module, "DEFAULT_PERCEPTION_CONFIG", p)
    refused(None, "step_widths")


def test_float_ranges_are_finite() -> None:
    for sec, f in all_fields():
        lo, hi = f.metadata["range"]
        assert math.isfinite(lo) and math.isfinite(hi) and lo <= hi, f"{sec}.{f.name}"


@pytest.mark.parametrize(
    ("sec", "f"), switch_fields(), ids=[f"{s}.{f.name}" for s, f in switch_fields()]
)
def test_switches_load_as_booleans_and_refuse_anything_else(
    sec: str, f: dataclasses.Field, tmp_path: Path
) -> None:
    shipped = getattr(getattr(load_perception_config(), sec), f.name)
    assert type(shipped) is bool
    flipped = user_file(tmp_path, yaml.safe_dump({sec: {f.name: not shipped}}), "flip.yaml")
    assert getattr(getattr(load_perception_config(flipped), sec), f.name) is (not shipped)
    for bad in (1, "yes", 0.0):
        path = user_file(tmp_path, yaml.safe_dump({sec: {f.name: bad}}), "bad.yaml")
        with pytest.raises(ConfigError, match=f.name):
            load_perception_config(path)


def test_the_segmenter_is_one_of_three_and_the_model_file_a_string(tmp_path: Path) -> None:
    for name in ("learned", "classical", "auto"):
        path = user_file(tmp_path, yaml.safe_dump({"segmentation": {"segmenter": name}}), "s.yaml")
        assert load_perception_config(path).segmentation.segmenter == name
    for bad in ("neural", 1, ""):
        path = user_file(tmp_path, yaml.safe_dump({"segmentation": {"segmenter": bad}}), "b.yaml")
        with pytest.raises(ConfigError, match=r"segmentation\.segmenter"):
            load_perception_config(path)
    path = user_file(tmp_path, yaml.safe_dump({"segmentation": {"model_file": 3}}), "m.yaml")
    with pytest.raises(ConfigError, match=r"segmentation\.model_file"):
        load_perception_config(path)
