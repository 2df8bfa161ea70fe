"""Untraced cable: the stretches of the picture's cable that no trace covers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.output.overlay import UNTRACED_COLOUR, draw_overlay
from app.output.traces_json import traces_document
from app.perception.pipeline import perceive
from app.perception.segmentation import segment_cables
from app.perception.types import StopReason, Trace
from app.perception.untraced import NOTHING_UNTRACED, find_untraced_cable
from app.scenes.synthetic import render_paths
from tests.perception.conftest import hubs_for, spec, wave


def _arc(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def _two_waves(w: int, h: int, cw: float):
    hubs = hubs_for(w, h, cw)
    x0, x1 = hubs[0][2], hubs[1][0]
    # Opposite phases: the two cables cross steeply, which the tracer passes.
    return [
        wave(x0, x1, h / 2 - 2 * cw, 22 * cw, 2.0),
        wave(x0, x1, h / 2 + 2 * cw, 22 * cw, 2.0, np.pi),
    ]


def _loop_cable(w: int, h: int, cw: float):
    """A straight cable with one loop above it, and a trace that cuts straight across it."""
    hubs = hubs_for(w, h, cw)
    x0, x1 = hubs[0][2], hubs[1][0]
    t = np.linspace(0, 1, 1600)
    loop = np.clip((t - 0.4) / 0.2, 0, 1) * 2 * np.pi
    r = 10.0 * cw
    inside = (t > 0.4) & (t < 0.6)
    x = x0 + (x1 - x0) * t - 1.6 * r * np.sin(loop) * inside
    y = h / 2 - r * (1 - np.cos(loop))
    cable = np.stack([x, y], axis=1)
    cut = np.stack([np.linspace(x0, x1, 800), np.full(800, h / 2)], axis=1)
    return cable, Trace(0, cut, StopReason.CONNECTOR, 1), hubs


@pytest.mark.parametrize(
    "size, cw, look",
    [
        ((960, 540), 6.0, {}),
        ((960, 540), 6.0, {"noise_sigma": 8.0}),
        ((1920, 1080), 9.0, {}),
        ((1920, 1080), 12.0, {"blur_sigma": 2.0}),
        ((960, 540), 6.0, {"polarity": "dark_on_light", "lighting_gradient": 0.4}),
    ],
    ids=["plain", "noisy", "1080p", "1080p-wide-blurred", "dark-on-light"],
)
def test_traces_that_explain_every_cable_leave_nothing_untraced(cfg, size, cw, look):
    w, h = size
    hubs = hubs_for(w, h, cw)
    scene = render_paths(_two_waves(w, h, cw), spec(w, h, cw, **look), seed=1, hubs=hubs)
    result = perceive(scene.image, cfg)
    assert all(c.resolved for c in result.cables) and len(result.cables) == 2
    assert result.untraced.share < 0.01
    assert not any("lies on no trace" in m for m in result.warnings)


def test_a_cable_no_trace_runs_along_is_found_along_its_whole_length(cfg):
    w, h, cw = 960, 540, 6.0
    paths = _two_waves(w, h, cw)
    scene = render_paths(paths, spec(w, h, cw), seed=2, hubs=hubs_for(w, h, cw))
    # Trace only the first cable, from both of its ends.
    ends = [tuple(paths[0][0]), tuple(paths[0][-1])]
    result = perceive(scene.image, cfg, starts=ends)
    untraced = result.untraced
    assert untraced.stretches
    points = np.vstack(untraced.stretches)
    # Every untraced point lies on the second cable, and it is about all of it (less its ends
    # at the hubs and the crossings, where the first cable's traces cover it).
    d = np.min(np.linalg.norm(points[:, None, :] - paths[1][None, ::2, :], axis=2), axis=1)
    assert d.max() <= 1.5 * cw
    assert 0.6 * _arc(paths[1]) <= untraced.length_px <= 1.05 * _arc(paths[1])
    assert 0.35 <= untraced.share <= 0.6
    assert any("lies on no trace" in m for m in result.warnings)
    doc = json.loads(json.dumps(traces_document(result, "scene.png")))
    assert doc["untraced"]["share"] == pytest.approx(untraced.share, abs=1e-4)
    assert sum(len(s["points"]) for s in doc["untraced"]["stretches"]) == len(points)
    # The overlay dashes it: about half of its pixels carry the untraced colour.
    overlay = draw_overlay(scene.image, result)
    xy = np.round(points).astype(int)
    marked = np.all(overlay[xy[:, 1], xy[:, 0]] == UNTRACED_COLOUR, axis=1)
    assert 0.3 <= marked.mean() <= 0.8


@pytest.mark.parametrize("scale", [1, 2])
def test_a_loop_a_trace_cuts_across_is_found_where_it_is(cfg, scale):
    w, h, cw = 960 * scale, 540 * scale, 6.0 * scale
    cable, cut, hubs = _loop_cable(w, h, cw)
    scene = render_paths([cable], spec(w, h, cw), seed=3, hubs=hubs)
    seg = segment_cables(scene.image, cfg.segmentation)
    untraced = find_untraced_cable(seg, [cut], [], [], cfg.untraced)
    # The loop, less the part of it within a width of the trace.
    off_trace = np.abs(cable[:, 1] - h / 2) > cfg.untraced.cover_widths * cw
    expected = float(np.linalg.norm(np.diff(cable, axis=0), axis=1)[off_trace[1:]].sum())
    assert 0.7 * expected <= untraced.length_px <= 1.1 * expected
    points = np.vstack(untraced.stretches)
    assert np.all(points[:, 1] < h / 2 - 0.5 * cw)  # above the trace, on the loop
    assert np.ptp(points[:, 0]) < 0.3 * w
    # The same picture at twice the size gives the same share: the measure is in widths.
    line = _arc(cable) - expected
    assert untraced.share == pytest.approx(expected / (expected + line), abs=0.06)


def test_the_cable_at_hubs_and_connectors_is_not_counted(cfg):
    w, h, cw = 960, 540, 6.0
    scene = render_paths(_two_waves(w, h, cw), spec(w, h, cw), seed=4, hubs=hubs_for(w, h, cw))
    seg = segment_cables(scene.image, cfg.segmentation)
    result = perceive(scene.image, cfg)
    # With both cables traced, nothing is left: not the plugs' ends, not the hubs' edges.
    assert result.untraced.share < 0.01, result.untraced.length_px
    # With no trace at all, all the cable is untraced except near the hubs and connectors.
    bare = find_untraced_cable(seg, [], result.hubs, result.connectors, cfg.untraced)
    assert bare.share == pytest.approx(1.0, abs=0.02)
    for stretch in bare.stretches:
        for c in result.connectors:
            near = np.linalg.norm(stretch - np.asarray(c.xy), axis=1).min()
            assert near >= cfg.untraced.hub_margin_widths * cw - 2.0


def test_an_image_without_cable_has_nothing_untraced(cfg):
    blank = np.full((300, 400, 3), 40, np.uint8)
    result = perceive(blank, cfg)
    assert result.untraced is NOTHING_UNTRACED
    assert traces_document(result, "blank.png")["untraced"] == {
        "share": 0.0,
        "length_px": 0.0,
        "stretches": [],
    }
