"""What the single-primitive benches share: the before-and-after picture, the cell format."""

from __future__ import annotations

import numpy as np
import pytest

from app.tree.bench_cell import BenchPictureError, before_after_picture, fmt, write_picture


def test_the_picture_is_the_two_crops_side_by_side_with_the_path_on_both():
    before = np.zeros((300, 500, 3), np.uint8)
    after = np.full((300, 500, 3), 40, np.uint8)
    path = np.array([[200.0, 150.0], [260.0, 150.0]])
    picture = before_after_picture(before, after, path, width_px=5.0)
    # 12 widths (60 px) around the path: x 140..320, y 90..210, each side; a 4 px bar between.
    assert picture.shape == (121, 2 * 181 + 4, 3)
    left, bar, right = picture[:, :181], picture[:, 181:185], picture[:, 185:]
    assert (bar == 255).all()
    cyan = np.array([0, 220, 255])
    for side, background in ((left, 0), (right, 40)):
        on_path = side[60, 60:121]  # the path's row, from its start to its end
        assert (np.abs(on_path.astype(int) - cyan).sum(axis=1) < 60).mean() > 0.9
        assert (side[5, :] == background).all()  # away from the path: the image itself
    # Near the border the crop is cut to the image.
    corner = before_after_picture(before, after, np.array([[2.0, 2.0], [30.0, 2.0]]), width_px=5.0)
    assert corner.shape == (63, 2 * 91 + 4, 3)


def test_a_picture_that_cannot_be_written_is_a_one_line_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(BenchPictureError, match="cannot write"):
        write_picture(blocker / "x.png", np.zeros((4, 4, 3), np.uint8))


def test_a_missing_value_is_a_dash_in_the_tables():
    assert fmt(None) == "–"
    assert fmt(2.345) == "2.3" and fmt(2.345, 2) == "2.35"
