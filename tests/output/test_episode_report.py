"""The episode report: one self-contained HTML file a person opens to follow an episode."""

from __future__ import annotations

import base64
import re

import cv2
import numpy as np
import pytest

from app.errors import TraceError
from app.output.episode_report import MAX_WIDTH_PX, MissingEpisodeFileError, write_report


def _write_image(path, width=160, height=90, value=80):
    path.parent.mkdir(parents=True, exist_ok=True)
    image = np.full((height, width, 3), value, np.uint8)
    cv2.line(image, (0, 0), (width - 1, height - 1), (255, 255, 255), 3)
    assert cv2.imwrite(str(path), image)


def make_episode(run_dir, message="", why="tangential point between traces 0 and 3"):
    for i in range(2):
        _write_image(run_dir / f"step_{i:02d}" / "image.png", value=40 + i)
        _write_image(run_dir / f"step_{i:02d}" / "overlay.png", value=120 + i)
    first = {
        "index": 0,
        "image": "step_00/image.png",
        "overlay": "step_00/overlay.png",
        "traces": "step_00/traces.json",
        "percent_correct": 72.3,
        "resolved_pairs": 1,
        "cables_estimated": 3,
        "untraced_share": 0.1234,
        "divergence_points": [
            {"xy": [812.0, 533.0], "kind": "tangential", "traces": [0, 3], "plan": "push"}
        ],
        "objects": [{"id": 0, "occludes": [2]}],
        "action": {
            "primitive": "push",
            "target_xy": [812.0, 533.0],
            "arm": "left",
            "why": why,
            "outcome": "success",
            "message": message,
            "tried": [
                {
                    "primitive": "dilation",
                    "target_xy": [400.0, 300.0],
                    "why_not": "planning failure: no IK for the left arm",
                }
            ],
        },
        "tree": "[-] Episode [✓]\n    --> Observe [✓]",
        "perception_s": 0.9,
        "motion_sim_s": 8.4,
        "wall_s": 12.0,
    }
    last = {
        "index": 1,
        "image": "step_01/image.png",
        "overlay": "step_01/overlay.png",
        "traces": "step_01/traces.json",
        "percent_correct": None,
        "resolved_pairs": 3,
        "cables_estimated": 3,
        "divergence_points": [],
        "objects": [],
        "action": None,
        "tree": "[-] Episode [✓]",
        "perception_s": 0.8,
        "motion_sim_s": 0.0,
        "wall_s": 1.0,
    }
    return {
        "title": "TRACE episode: tier 3, seed 0, foreground clutter",
        "scene": {"tier": 3, "seed": 0, "clutter": "foreground", "cables": 3, "crossings": 28},
        "steps": [first, last],
        "final": {
            "initial_percent": 72.3,
            "final_percent": None,
            "primitives": {"declutter": 1, "dilation": 0, "push": 3},
            "all_correct": False,
            "steps": 2,
            "wall_s": 140.0,
            "ended": "resolved",
            "end_message": "every pair resolved and consistent",
        },
        "tree_files": {"dot": "tree.dot", "txt": "tree.txt"},
    }


def _data_uris(text):
    return re.findall(r'src="(data:image/(?:png|jpeg|svg\+xml);base64,[A-Za-z0-9+/=]+)"', text)


def _decode(uri):
    raw = base64.b64decode(uri.split(",", 1)[1])
    return cv2.imdecode(np.frombuffer(raw, np.uint8), cv2.IMREAD_COLOR)


def test_report_embeds_every_step_image_and_links_nothing_outside(tmp_path):
    episode = make_episode(tmp_path)
    (tmp_path / "tree.txt").write_text("[-] Episode [✓] final tree", encoding="utf-8")
    out = write_report(tmp_path, episode)
    assert out == tmp_path / "report.html"
    text = out.read_text(encoding="utf-8")
    uris = _data_uris(text)
    assert len(uris) == 4  # image and overlay of both steps
    # Each is the step's own picture (the grey level identifies it).
    levels = sorted(int(_decode(u)[5, 100, 0]) for u in uris)
    assert levels == [40, 41, 120, 121]
    for attr, value in re.findall(r'\b(src|href)\s*=\s*"([^"]*)"', text):
        assert value.startswith("data:" if attr == "src" else "#"), (attr, value[:40])
    assert "<script" not in text.lower()
    assert "http://" not in text and "https://" not in text and "url(" not in text
    # What a person looks for.
    for expected in [
        "TRACE episode: tier 3, seed 0, foreground clutter",
        "72.3 %",
        "push",
        "dilation",
        "planning failure: no IK for the left arm",
        "tangential",
        "(812, 533)",
        "every pair resolved and consistent",
        "final tree",
        "12.3 %",  # the first step's untraced cable
    ]:
        assert expected in text, expected
    assert "No primitive ran in this step." in text
    assert "n/a (no ground truth)" in text


def test_report_escapes_text_from_the_episode(tmp_path):
    evil = "<script>alert('x')</script>"
    episode = make_episode(tmp_path, message=evil, why="a & b <b>bold</b>")
    episode["title"] = "<img src=x onerror=alert(1)>"
    episode["steps"][0]["tree"] = "--> <script>tree</script>"
    text = write_report(tmp_path, episode).read_text(encoding="utf-8")
    assert "<script" not in text.lower()
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;" in text
    assert "a &amp; b &lt;b&gt;bold&lt;/b&gt;" in text
    assert "<img src=x" not in text
    assert "&lt;img src=x onerror=alert(1)&gt;" in text


def test_a_missing_image_is_a_clear_error_naming_it(tmp_path):
    episode = make_episode(tmp_path)
    (tmp_path / "step_01" / "overlay.png").unlink()
    with pytest.raises(MissingEpisodeFileError, match=r"step_01[/\\]overlay\.png") as info:
        write_report(tmp_path, episode)
    assert isinstance(info.value, TraceError) and isinstance(info.value, FileNotFoundError)
    assert "step 1" in str(info.value)
    assert not (tmp_path / "report.html").exists()


def test_a_large_png_is_downscaled_and_embedded_as_jpeg(tmp_path):
    episode = make_episode(tmp_path)
    rng = np.random.default_rng(0)
    noise = rng.integers(0, 256, (900, 1800, 3), dtype=np.uint8)  # about 4.9 MB as PNG
    assert cv2.imwrite(str(tmp_path / "step_00" / "image.png"), noise)
    text = write_report(tmp_path, episode).read_text(encoding="utf-8")
    uris = _data_uris(text)
    big = [u for u in uris if u.startswith("data:image/jpeg")]
    assert len(big) == 1
    assert _decode(big[0]).shape[1] == MAX_WIDTH_PX
    assert len(text) < 2_000_000


def test_tree_picture_is_embedded_when_the_episode_has_one(tmp_path):
    episode = make_episode(tmp_path)
    svg = '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"></svg>'
    (tmp_path / "tree.svg").write_text(svg, encoding="utf-8")
    episode["tree_files"]["svg"] = "tree.svg"
    text = write_report(tmp_path, episode).read_text(encoding="utf-8")
    svgs = [u for u in _data_uris(text) if u.startswith("data:image/svg+xml")]
    assert len(svgs) == 1
    assert base64.b64decode(svgs[0].split(",", 1)[1]).decode() == svg
