"""The simulated cell's benchmark: how far a push moved the cables, by distance from its path."""

from __future__ import annotations

import numpy as np

from app.backends.sim_bench import displacement_by_distance


def test_displacement_is_measured_in_bands_of_distance_from_the_push_path():
    path = np.array([[0.0, -0.05], [0.0, 0.05]])  # a push along y through the origin
    # One cable along x at y = 0, points every 1 cm from x = -0.30 to 0.30 m.
    x = np.linspace(-0.30, 0.30, 61)
    before = [np.stack([x, np.zeros_like(x), np.full_like(x, 0.01)], axis=1)]
    after = [before[0].copy()]
    near = np.abs(x) < 0.025  # pushed 20 mm along the path
    after[0][near, 1] += 0.020
    middle = (np.abs(x) >= 0.05) & (np.abs(x) < 0.09)  # dragged 4 mm
    after[0][middle, 1] += 0.004
    after[0][np.abs(x) > 0.2, 2] += 0.05  # lifted far away: not a horizontal move
    moved = displacement_by_distance(before, after, path)
    np.testing.assert_allclose(moved, [0.020, 0.004, 0.0], atol=1e-9)
    # A band no point lies in is 0, not an error.
    assert displacement_by_distance(before, after, path, [(5.0, 6.0)]) == [0.0]
