"""The cell config loader accepts the shipped file and refuses bad ones in one line."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from app.errors import TraceError
from app.sim.cell_config import DEFAULT_CELL_CONFIG, CellConfigError, load_cell_config

ROBOT_YAML = DEFAULT_CELL_CONFIG.parent / "robot.yaml"


def _write(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load(DEFAULT_CELL_CONFIG.read_text())
    edit(data)
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_shipped_file_loads_and_matches_the_robot_cell() -> None:
    cfg = load_cell_config()
    ws = cfg.workspace
    area_cm2 = (ws.x_max_m - ws.x_min_m) * (ws.y_max_m - ws.y_min_m) * 1e4
    assert 5000 <= area_cm2 <= 6000
    assert abs(ws.x_min_m - 0.15) < 1e-9 and abs(sum(ws.centre_xy[1:])) < 1e-9
    robot = yaml.safe_load(ROBOT_YAML.read_text())
    assert cfg.table.surface_z_m == robot["table"]["surface_z_m"]
    assert (cfg.hubs.along_m, cfg.hubs.across_m) == (0.08, 0.05)
    assert cfg.cable.length_m == 1.8 and cfg.cable.diameter_m == 0.004


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d["cable"].pop("diameter_m"), "cable: missing key(s) diameter_m"),
        (lambda d: d["hubs"].update(colour="black"), "hubs: unknown key(s) colour"),
        (lambda d: d["cable"].update(diameter_m=0.5), "cable.diameter_m: 0.5 is outside"),
        (lambda d: d["simulation"].update(solver_iterations=2.5), "expected an integer"),
        (lambda d: d["simulation"].update(cone_friction=1), "expected true or false"),
        (
            lambda d: d["simulation"].update(contact_breaking_threshold_m=0.0),
            "simulation.contact_breaking_threshold_m: 0.0 is outside",
        ),
        (lambda d: d["table"].update(colour_rgb=[0.1, 0.1]), "expected 3 values"),
        (
            lambda d: d["table"].update(colour_rgb=[0.1, 0.1, 2.0]),
            "table.colour_rgb[2]: 2.0 is outside",
        ),
        (lambda d: d["objects"].update(count_min=5, count_max=3), "count_min"),
        (lambda d: d["workspace"].update(x_max_m=1.5), "must lie on the table"),
        (lambda d: d["cable"].update(mass_per_m_kg="heavy"), "expected a number"),
        (lambda d: d.pop("render"), "missing key(s) render"),
        (lambda d: d["robot"].update(urdf_file=3), "robot.urdf_file: expected a non-empty string"),
        (lambda d: d["robot"].update(park_left_rad=[0.0] * 6), "expected 7 values"),
    ],
)
def test_bad_files_are_refused_in_one_line(tmp_path: Path, edit, words: str) -> None:
    with pytest.raises(CellConfigError) as err:
        load_cell_config(_write(tmp_path, edit))
    assert words in str(err.value)
    assert "\n" not in str(err.value)
    assert isinstance(err.value, TraceError)


def test_missing_and_malformed_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(CellConfigError, match="not found"):
        load_cell_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("table: [1, 2\n")
    with pytest.raises(CellConfigError, match="not valid YAML"):
        load_cell_config(bad)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(CellConfigError, match="expected a mapping"):
        load_cell_config(bad)
