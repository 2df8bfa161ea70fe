"""perceive() on arbitrary small pictures: never raises, never hangs, never reports nonsense.

Random sizes (64..300 px a side) and contents (noise, straight strokes of any width and grey,
dark blocks that may look like hubs, flat images), with or without user start points. Whatever
the picture, every reported cable has a finite path inside the image, starting at a connector.
"""

from __future__ import annotations

import math
import time

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.config import PerceptionConfig, load_perception_config
from app.perception.pipeline import perceive

TIME_LIMIT_S = 5.0  # generous: these images take well under 0.1 s each


@pytest.fixture(scope="module")
def cfg() -> PerceptionConfig:
    return load_perception_config()


def make_image(kind: str, w: int, h: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if kind == "constant":
        return np.full((h, w, 3), int(rng.integers(0, 256)), np.uint8)
    if kind == "noise":
        return rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    img = np.full((h, w, 3), int(rng.integers(0, 256)), np.uint8)
    for _ in range(int(rng.integers(1, 9))):
        x0, x1 = (int(v) for v in rng.integers(-20, w + 20, 2))
        y0, y1 = (int(v) for v in rng.integers(-20, h + 20, 2))
        colour = tuple(int(v) for v in rng.integers(0, 256, 3))
        cv2.line(img, (x0, y0), (x1, y1), colour, int(rng.integers(1, 14)), cv2.LINE_AA)
    if kind == "lines_and_blocks":
        for _ in range(int(rng.integers(1, 4))):
            x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
            bw, bh = (int(v) for v in rng.integers(4, 80, 2))
            cv2.rectangle(img, (x, y), (x + bw, y + bh), (int(rng.integers(0, 50)),) * 3, -1)
        noise = rng.normal(0.0, float(rng.uniform(0, 8)), img.shape)
        img = np.clip(img + noise, 0, 255).astype(np.uint8)
    return img


@settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    kind=st.sampled_from(["constant", "noise", "lines", "lines_and_blocks"]),
    w=st.integers(64, 300),
    h=st.integers(64, 300),
    seed=st.integers(0, 2**32 - 1),
    starts=st.one_of(
        st.none(),
        st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=1, max_size=4),
    ),
)
def test_perceive_is_robust_on_arbitrary_images(
    cfg: PerceptionConfig,
    kind: str,
    w: int,
    h: int,
    seed: int,
    starts: list[tuple[float, float]] | None,
) -> None:
    rgb = make_image(kind, w, h, seed)
    assert rgb.shape == (h, w, 3) and rgb.dtype == np.uint8
    points = None if starts is None else [(fx * (w - 1), fy * (h - 1)) for fx, fy in starts]

    t0 = time.perf_counter()
    result = perceive(rgb, cfg, starts=points)
    elapsed = time.perf_counter() - t0
    assert elapsed < TIME_LIMIT_S, f"perceive took {elapsed:.1f} s on a {w}x{h} {kind} image"

    assert (result.width, result.height) == (w, h)
    assert math.isfinite(result.cable_width_px) and result.cable_width_px >= 0
    if points is not None:
        assert len(result.connectors) == len(points)
    conn_ids = {c.id for c in result.connectors}
    for c in result.connectors:
        assert all(math.isfinite(v) for v in c.xy)
        assert -0.5 <= c.xy[0] <= w - 0.5 and -0.5 <= c.xy[1] <= h - 0.5
    for cab in result.cables:
        path = np.asarray(cab.path, dtype=float)
        assert path.ndim == 2 and path.shape[1] == 2 and len(path) >= 1
        assert np.all(np.isfinite(path)), f"cable {cab.id} has a non-finite point"
        assert np.all((path[:, 0] >= -0.5) & (path[:, 0] <= w - 0.5)), f"cable {cab.id} x"
        assert np.all((path[:, 1] >= -0.5) & (path[:, 1] <= h - 0.5)), f"cable {cab.id} y"
        assert cab.connectors[0] in conn_ids
        assert cab.connectors[1] is None or cab.connectors[1] in conn_ids
    for key in ("total", "per_cable"):
        assert math.isfinite(result.timing_s[key]) and result.timing_s[key] >= 0
    if kind == "constant" and points is None:
        assert not result.cables and not result.connectors, "cables found in a flat image"
