"""The backward check (app/perception/backward_check.py): the junction guide asked along each
trace run backwards disagrees where a trace switched cables, and not along a trace that
follows its cable."""

from __future__ import annotations

import numpy as np
import pytest

from app.perception.backward_check import BackwardChecker
from app.perception.junction_model import load_junction_model
from app.perception.segmentation import segment_cables
from app.perception.types import StopReason, Trace
from app.scenes.synthetic import render_paths
from tests.perception.conftest import spec

W, H = 960, 540


def _crossing(width: float, angle_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two straight cables crossing in the middle of the picture at ``angle_deg``, and where."""
    x = np.linspace(0.08 * W, 0.92 * W, 600)
    slope = np.tan(np.radians(angle_deg / 2.0))
    mid = np.array([W / 2.0, H / 2.0])
    a = np.stack([x, H / 2.0 + (x - mid[0]) * slope], 1)
    b = np.stack([x, H / 2.0 - (x - mid[0]) * slope], 1)
    return a, b, mid


def _trace(path: np.ndarray) -> Trace:
    return Trace(0, path, StopReason.CONNECTOR, None)


def _switched(a: np.ndarray, b: np.ndarray, mid: np.ndarray) -> np.ndarray:
    """Along ``a`` up to the crossing, then on along ``b``: a trace that took the wrong branch."""
    cut = len(a) // 2
    return np.vstack([a[:cut], b[cut:]])


@pytest.mark.parametrize(
    "width, angle, look",
    [
        (6.0, 45.0, {}),
        (10.0, 35.0, {"polarity": "dark_on_light"}),
        (8.0, 60.0, {"blur_sigma": 1.2, "noise_sigma": 5.0}),
        (6.0, 45.0, {"rim_strength": 0.0, "shading": 0.0}),
    ],
    ids=["plain", "wide-dark-on-light", "blur-noise", "flat"],
)
def test_a_trace_that_switched_cables_at_a_crossing_disagrees_there(cfg, width, angle, look):
    a, b, mid = _crossing(width, angle)
    scene = render_paths([a, b], spec(W, H, width, **look), seed=3, hubs=None)
    seg = segment_cables(scene.image, cfg.segmentation)
    guide = load_junction_model(cfg.tracer)
    deg, ratio = cfg.redraws.disagreement_deg, cfg.redraws.disagreement_ratio

    checker = BackwardChecker(seg, guide, deg, ratio)
    right = checker.check([_trace(p) for p in (a, b, a[::-1], b[::-1])])
    assert right.asked >= 8  # the guide was asked around the crossing
    assert right.disagreements <= 1

    wrong = checker.check([_trace(_switched(a, b, mid))])
    assert wrong.disagreements >= 1
    near = [np.linalg.norm(np.array(p) - mid) for p in wrong.places]
    assert min(near) <= 3.0 * seg.cable_width_px


def test_an_empty_picture_or_no_trace_asks_nothing(cfg):
    guide = load_junction_model(cfg.tracer)
    blank = segment_cables(np.full((200, 300, 3), 40, np.uint8), cfg.segmentation)
    line = _trace(np.array([[10.0, 10.0], [50.0, 10.0]]))
    assert BackwardChecker(blank, guide, 15.0, 3.0).check([line]).asked == 0
    a, b, _ = _crossing(6.0, 45.0)
    seg = segment_cables(render_paths([a, b], spec(W, H, 6.0), seed=0).image, cfg.segmentation)
    checker = BackwardChecker(seg, guide, 15.0, 3.0)
    none = checker.check([])
    assert none.asked == 0 and none.places == ()
    short = checker.check([_trace(a[:5])])  # shorter than its history
    assert short.asked == 0
