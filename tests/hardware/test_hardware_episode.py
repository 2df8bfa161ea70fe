"""Whole episodes of the tree on the real-cell backend, against the loopback controller: a dry
run plans and checks pushes and sends nothing; a real run streams the push over EGM; a fault
ends the episode cleanly with nothing sent afterwards; and ``run.py --backend yumi --dry-run``
works end to end with a camera replaying a video."""

# Fixtures imported from another conftest are used by parameter name (pytest injects them).
# ruff: noqa: F811

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from app.cli import main
from app.hardware.real_cell_config import RealCellConfig, load_real_cell_config
from app.robot.kinematics import ARMS, YumiKinematics, chain_to_controller
from app.sim.camera import Camera, load_camera_config
from app.tree.episode_state import EndReason
from app.tree.hardware_episode import run_hardware_episode
from tests.hardware.conftest import Frames
from tests.tree.conftest import (  # noqa: F401  (shared fixtures)
    H,
    W,
    explained_cfg,
    shallow_scene,
    steep_scene,
    trace_cfg,
    with_tree,
)

REPO = Path(__file__).resolve().parents[2]


def camera_file(path: Path) -> Path:
    """The shipped camera at the tree scenes' size (960x540: half the resolution)."""
    cam = Camera(load_camera_config()).scaled(W / 1920)
    cfg = cam.cfg
    doc = {
        "image": {"width_px": cfg.image.width_px, "height_px": cfg.image.height_px},
        "intrinsics": dataclasses.asdict(cfg.intrinsics),
        "distortion": dataclasses.asdict(cfg.distortion),
        "extrinsics": {
            "position_m": list(cfg.extrinsics.position_m),
            "rotation_world_from_camera": [
                list(r) for r in cfg.extrinsics.rotation_world_from_camera
            ],
        },
        "clip": dataclasses.asdict(cfg.clip),
    }
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture
def scene_cell(cell: RealCellConfig, tmp_path: Path) -> RealCellConfig:
    files = dataclasses.replace(
        cell.files, camera_calibration_file=str(camera_file(tmp_path / "camera.yaml"))
    )
    device = dataclasses.replace(cell.camera_device, width_px=W, height_px=H)
    return dataclasses.replace(cell, files=files, camera_device=device)


def sessions(controller) -> int:
    return sum(peer.sessions for peer in controller.egm.values())


def test_a_dry_run_plans_and_checks_a_push_and_sends_nothing(
    controller, scene_cell, trace_cfg, shallow_scene, tmp_path
):
    config = with_tree(trace_cfg, max_steps=2)
    episode = run_hardware_episode(
        scene_cell, config, tmp_path / "run", dry_run=True, frames=Frames(shallow_scene)
    )
    pushes = [s for s in episode.result.steps if s.action and s.action.primitive]
    assert pushes, [s.action for s in episode.result.steps]
    assert any("contact" in line for line in episode.dry_run_log)
    assert controller.rws.posts() == []
    assert sessions(controller) == 0
    assert (tmp_path / "run" / "report.html").is_file()
    assert episode.metrics is not None and episode.metrics["initial_percent"] is None


def test_a_resolved_scene_ends_at_once_after_one_picture_with_the_arms_out_of_view(
    controller, scene_cell, trace_cfg, steep_scene, kin: YumiKinematics
):
    episode = run_hardware_episode(scene_cell, trace_cfg, None, frames=Frames(steep_scene))
    assert episode.result.end.reason is EndReason.RESOLVED
    assert [s.action for s in episode.result.steps if s.action and s.action.primitive] == []
    # each arm folded out of the camera's view for the picture, then went home: two sessions
    for arm in ARMS:
        assert controller.egm[arm].sessions == 2
        view = scene_cell.view_posture
        folded = np.degrees(getattr(view, arm).by_controller_joint())
        assert any(np.allclose(t, folded, atol=1e-3) for t in controller.egm[arm].received)
        home = np.degrees(chain_to_controller(kin.nominal(arm)))
        assert np.allclose(controller.rws.jointtargets[f"ROB_{arm[0].upper()}"], home, atol=0.2)


def test_a_view_posture_that_leaves_an_arm_in_view_is_refused(
    controller, scene_cell, trace_cfg, steep_scene, kin: YumiKinematics
):
    from app.errors import ConfigError

    # home: the left arm hangs over the workspace, in the picture
    home = trace_cfg.robot.nominal_posture.left
    cell = dataclasses.replace(
        scene_cell, view_posture=dataclasses.replace(scene_cell.view_posture, left=home)
    )
    with pytest.raises(ConfigError, match="left arm"):
        run_hardware_episode(cell, trace_cfg, None, frames=Frames(steep_scene))
    assert controller.rws.posts() == []


def test_a_push_is_streamed_to_the_controller_in_range_and_the_arm_goes_home(
    controller, scene_cell, trace_cfg, shallow_scene, kin: YumiKinematics
):
    config = with_tree(trace_cfg, max_steps=1)
    episode = run_hardware_episode(scene_cell, config, None, frames=Frames(shallow_scene))
    step = episode.result.steps[0]
    assert step.action is not None and step.action.primitive is not None
    assert step.action.outcome is not None and step.action.outcome.ok, step.action.outcome
    arm = step.action.arm
    got = np.vstack(controller.egm[arm].received)
    lo, hi = (np.degrees(chain_to_controller(v)) for v in kin.joint_limits(arm))
    assert np.all(got >= lo - 1e-6) and np.all(got <= hi + 1e-6)
    # each motion of the push is one EGM session, opened and closed through RAPID
    task = f"T_ROB_{arm[0].upper()}/"
    posts = [(k, v) for k, v in controller.variable_posts() if k.startswith(task)]
    sets = [v for k, v in posts if k.endswith("trace_command")]
    stops = [v for k, v in posts if k.endswith("trace_stop")]
    assert sets.count("1") == len(stops) == controller.egm[arm].sessions >= 3
    # the arm ended home: the controller's joints are the nominal posture
    home = np.degrees(chain_to_controller(kin.nominal(arm)))
    assert np.allclose(controller.rws.jointtargets[f"ROB_{arm[0].upper()}"], home, atol=0.2)


def test_a_fault_mid_episode_ends_it_cleanly_and_nothing_is_sent_afterwards(
    controller, scene_cell, trace_cfg, shallow_scene
):
    for peer in controller.egm.values():
        peer.silent_after = 40
    episode = run_hardware_episode(scene_cell, trace_cfg, None, frames=Frames(shallow_scene))
    assert episode.result.end.reason is EndReason.FAULT
    assert "stopped answering" in episode.result.end.message
    # the last thing sent was the faulted motion's start: no stop, no home, no second try
    assert controller.variable_posts()[-1][0].endswith("trace_command")
    assert sessions(controller) == 1
    assert sum(len(p.received) for p in controller.egm.values()) <= 41


def test_run_py_backend_yumi_dry_run_end_to_end(
    controller, ports, shallow_scene, tmp_path, capsys, monkeypatch
):
    video = tmp_path / "camera.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (W, H))
    for _ in range(12):
        writer.write(cv2.cvtColor(shallow_scene, cv2.COLOR_RGB2BGR))
    writer.release()
    doc = yaml.safe_load((REPO / "robot_config" / "cell_real.yaml").read_text())
    for key in ("robot_file", "perception_file"):
        doc["files"][key] = str(REPO / "robot_config" / doc["files"][key])
    tree = yaml.safe_load((REPO / "robot_config" / "tree.yaml").read_text())
    tree["max_steps"] = 2
    (tmp_path / "tree.yaml").write_text(yaml.safe_dump(tree))
    doc["files"]["tree_file"] = "tree.yaml"
    doc["files"]["camera_calibration_file"] = camera_file(tmp_path / "cam.yaml").name
    for arm in ARMS:
        doc["arms"][arm]["egm_port"] = ports[arm]
    doc["camera_device"].update(device=str(video), width_px=W, height_px=H, warmup_frames=1)
    cell_file = tmp_path / "cell_real.yaml"
    cell_file.write_text(yaml.safe_dump(doc))
    load_real_cell_config(cell_file)  # the file the test wrote is a valid cell file
    out = tmp_path / "run"
    code = main(
        ["--backend", "yumi", "--dry-run", "--config", str(cell_file), "--out", str(out)]
        + ["--quiet-tree"]
    )
    text = capsys.readouterr().out
    assert code == 0, text
    assert "dry run, nothing is sent" in text
    assert "not sent (dry run)" in text
    assert (out / "report.html").is_file()
    assert controller.rws.posts() == []
    assert sessions(controller) == 0


def test_run_py_backend_yumi_without_a_calibration_says_how_to_make_one(
    controller, cell, tmp_path, capsys
):
    doc = yaml.safe_load((REPO / "robot_config" / "cell_real.yaml").read_text())
    doc["files"] = {k: str(REPO / "robot_config" / v) for k, v in doc["files"].items()}
    doc["files"]["camera_calibration_file"] = str(tmp_path / "missing.yaml")
    (tmp_path / "cell.yaml").write_text(yaml.safe_dump(doc))
    code = main(["--backend", "yumi", "--config", str(tmp_path / "cell.yaml")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "run.py calibrate" in err
