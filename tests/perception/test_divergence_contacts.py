"""Contacts of resolved pairs (app/perception/divergence.py): where a resolved pair's path
touches another cable's trace at a shallow angle, the pair may be a swap both its traces made
there, so the place is a divergence point; a steep crossing, a shared start beside a hub and
a contact with contacts off (the shipped config's choice) are not. Hand-made traces, one point
every 3 px."""

from __future__ import annotations

import dataclasses

import numpy as np

from app.evaluation.metric import resample_polyline
from app.perception.divergence import find_divergence_points
from app.perception.pairing import pair_traces
from app.perception.types import StopReason, Trace

WIDTH = 6.0
XS = np.arange(100.0, 1101.0, 3.0)


def _path(y: np.ndarray) -> np.ndarray:
    return resample_polyline(np.stack([XS, y], axis=1), 3.0)


def _touching(sign: float) -> np.ndarray:
    """From (100, 250 -/+ 60) down to touch the other cable at x = 600 (centrelines one width
    apart there, at about 14 degrees to each other) and back out."""
    return _path(250.0 + sign * (0.5 * WIDTH + 60.0 * np.abs(XS - 600.0) / 500.0))


def _crossing(sign: float) -> np.ndarray:
    """Straight across the other at x = 600, at 90 degrees between the two."""
    return _path(250.0 + sign * (XS - 600.0))


def _pairs(a: np.ndarray, b: np.ndarray) -> list[Trace]:
    """Every cable traced right from both ends: connectors 0-1 for ``a``, 2-3 for ``b``."""
    return [
        Trace(0, a, StopReason.CONNECTOR, 1),
        Trace(1, a[::-1], StopReason.CONNECTOR, 0),
        Trace(2, b, StopReason.CONNECTOR, 3),
        Trace(3, b[::-1], StopReason.CONNECTOR, 2),
    ]


def _points(traces, cfg, **change):
    div = dataclasses.replace(cfg.divergence, **({"contact_angle_deg": 30.0} | change))
    cables = pair_traces(traces, div.overlap_widths * WIDTH)
    assert all(c.resolved for c in cables)
    return find_divergence_points(traces, cables, WIDTH, div)


def test_a_shallow_touch_of_two_resolved_cables_is_one_point_where_they_touch(cfg):
    points = _points(_pairs(_touching(-1.0), _touching(1.0)), cfg)
    assert len(points) == 1
    np.testing.assert_allclose(points[0].xy, (600.0, 250.0), atol=WIDTH)


def test_the_swap_two_straight_traces_make_where_two_bent_cables_touch_is_a_point(cfg):
    """The cables are two Vs that touch at (600, 250), one from above and one from below; each
    cable's traces went straight on there, both ways, and met: two resolved pairs, both
    wrong, crossing at 14 degrees where the push belongs."""
    down_right = _path(190.0 + 120.0 * (XS - 100.0) / 1000.0)
    up_right = _path(310.0 - 120.0 * (XS - 100.0) / 1000.0)
    points = _points(_pairs(down_right, up_right), cfg)
    assert len(points) == 1
    np.testing.assert_allclose(points[0].xy, (600.0, 250.0), atol=WIDTH)


def test_a_steep_crossing_and_contacts_off_give_no_point(cfg):
    assert _points(_pairs(_crossing(-1.0), _crossing(1.0)), cfg) == []
    assert _points(_pairs(_touching(-1.0), _touching(1.0)), cfg, contact_angle_deg=0.0) == []
    assert cfg.divergence.contact_angle_deg == 0.0


def test_cables_side_by_side_where_they_leave_their_plugs_give_no_point(cfg):
    """Two cables leave neighbouring plugs one and a half widths apart and part after 6 widths:
    every cable does so beside a hub."""
    spread = np.clip(XS - 100.0 - 6.0 * WIDTH, 0.0, None) * 0.3
    a, b = _path(250.0 - 0.75 * WIDTH - spread), _path(250.0 + 0.75 * WIDTH + spread)
    assert _points(_pairs(a, b), cfg) == []
