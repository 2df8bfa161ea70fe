"""Where traces go wrong, by crossing angle: a trace that switches cables at a steep crossing,
one that switches lanes between two cables side by side, one that stops on an open cable, and
the bench row that counts them."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from app.evaluation.departure_angles import (
    BIN_NAMES,
    angle_bin_counts,
    caught_angles,
    departure_angles,
)
from app.evaluation.divergence_score import score_divergence
from app.evaluation.ground_truth import SceneGroundTruth
from tests.evaluation.truth_docs import truth_of_paths

WIDTH = 6.0


def _truth(paths: list[np.ndarray]) -> SceneGroundTruth:
    return truth_of_paths(paths, WIDTH, (1400, 1400))


def _segment(a, b, step: float = 2.0) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = int(np.ceil(np.linalg.norm(b - a) / step))
    return a + (b - a) * (np.arange(n + 1)[:, None] / n)


def _crossing(angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Cable 0 along x through (700, 700); cable 1 through the same point at ``angle_deg``."""
    a = _segment((200.0, 700.0), (1200.0, 700.0))
    t = np.radians(angle_deg)
    d = 500.0 * np.array([np.cos(t), np.sin(t)])
    b = _segment(np.array([700.0, 700.0]) - d, np.array([700.0, 700.0]) + d)
    return a, b


def _result(*paths: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(traces=[SimpleNamespace(path=p) for p in paths])


@pytest.mark.parametrize("angle", [20.0, 38.0, 60.0, 85.0])
def test_a_switch_at_a_crossing_has_the_crossing_angle(angle: float) -> None:
    a, b = _crossing(angle)
    gt = _truth([a, b])
    # Along cable 0 to the crossing, then out along cable 1.
    switched = np.concatenate([a[a[:, 0] <= 700.0], b[b[:, 0] > 700.0 + 1e-6]])
    angles = departure_angles(gt, _result(switched))
    assert len(angles) == 1
    assert angles[0] == pytest.approx(angle, abs=3.0)


def test_a_lane_switch_between_cables_side_by_side_is_near_zero() -> None:
    a = _segment((200.0, 700.0), (1200.0, 700.0))
    b = _segment((200.0, 700.0 + WIDTH), (1200.0, 700.0 + WIDTH))
    gt = _truth([a, b])
    trace = np.concatenate([a[a[:, 0] <= 600.0], b[b[:, 0] > 610.0]])
    angles = departure_angles(gt, _result(trace))
    assert len(angles) == 1 and angles[0] is not None and angles[0] < 5.0
    assert angle_bin_counts(angles)[0] == 1


def test_a_trace_lost_on_an_open_cable_has_no_angle() -> None:
    a, b = _crossing(60.0)
    gt = _truth([a, b])
    stopped = a[a[:, 0] <= 400.0]  # stops 300 px before the crossing, nothing near
    assert departure_angles(gt, _result(stopped)) == [None]


def test_right_traces_have_no_departure() -> None:
    a, b = _crossing(60.0)
    gt = _truth([a, b])
    assert departure_angles(gt, _result(a, b[::-1])) == []


def test_a_cable_coming_back_counts_as_another_stretch() -> None:
    """A loop: the cable runs along x, turns up and comes back down across itself at 90
    degrees; a trace that turns onto the returning stretch at the self-crossing."""
    out = _segment((200.0, 700.0), (900.0, 700.0))
    up = _segment((900.0, 700.0), (900.0, 500.0))
    back = _segment((900.0, 500.0), (700.0, 500.0))
    down = _segment((700.0, 500.0), (700.0, 1200.0))
    loop = np.concatenate([out, up[1:], back[1:], down[1:]])
    gt = _truth([loop])
    # Along the first stretch to x = 700, then down the returning stretch.
    trace = np.concatenate([out[out[:, 0] <= 700.0], down[down[:, 1] > 700.0]])
    angles = departure_angles(gt, _result(trace))
    assert len(angles) == 1 and angles[0] == pytest.approx(90.0, abs=3.0)


def test_angles_fall_in_their_bins() -> None:
    counts = angle_bin_counts([0.0, 14.9, 15.0, 29.0, 30.0, 44.9, 45.0, 90.0, None, None])
    assert dict(zip(BIN_NAMES, counts, strict=True)) == {
        "<15°": 2,
        "15-30°": 2,
        "30-45°": 2,
        "≥45°": 2,
        "none near": 2,
    }


def test_only_departures_near_a_divergence_point_count_as_caught() -> None:
    a, b = _crossing(60.0)
    gt = _truth([a, b])
    switched = np.concatenate([a[a[:, 0] <= 700.0], b[b[:, 0] > 700.0 + 1e-6]])
    stopped = a[::-1][a[::-1][:, 0] >= 1000.0]  # from cable 0's far end, lost on open cable

    def result(*points):
        r = _result(switched, stopped)
        r.divergence_points = [SimpleNamespace(xy=p) for p in points]
        return r

    def caught_departure_angles(gt, r):
        return caught_angles(departure_angles(gt, r), score_divergence(gt, r))

    angles = departure_angles(gt, result())
    assert len(angles) == 2 and angles[0] == pytest.approx(60.0, abs=3.0) and angles[1] is None
    assert caught_departure_angles(gt, result()) == []
    near = caught_departure_angles(gt, result((702.0, 703.0)))
    assert len(near) == 1 and near[0] == pytest.approx(60.0, abs=3.0)
    assert caught_departure_angles(gt, result((1000.0, 702.0))) == [None]
    assert caught_departure_angles(gt, result((702.0 + 4 * WIDTH, 703.0))) == []
