"""The one-way baseline: one trace per cable, accepted without a check from the other end, and
a trigger where a trace got lost."""

from __future__ import annotations

import numpy as np
import pytest

from app.perception.divergence import DivergenceKind
from app.perception.one_way import stop_triggers
from app.perception.pipeline import perceive
from app.perception.types import StopReason, Trace
from app.scenes.synthetic import render_paths
from tests.perception.conftest import hubs_for, spec, wave

W, H, CW = 960, 540, 6.0


def _scene(paths):
    return render_paths(paths, spec(W, H, CW), seed=0, hubs=hubs_for(W, H, CW)).image


def test_each_cable_is_traced_once_from_the_left_hub(cfg):
    x0, x1 = hubs_for(W, H, CW)[0][2], hubs_for(W, H, CW)[1][0]
    image = _scene([wave(x0, x1, H / 2 - 12, 130, 2.0), wave(x0, x1, H / 2 + 12, 130, 2.0, np.pi)])
    both = perceive(image, cfg)
    one = perceive(image, cfg, method="one-way")
    assert len(both.traces) == 4 and len(one.traces) == 2
    left = min(both.hubs, key=lambda h: h.box[0]).id
    hub_of = {c.id: c.hub for c in one.connectors}
    assert all(hub_of[t.start_connector] == left for t in one.traces)
    assert all(c.resolved for c in one.cables) and len(one.cables) == 2
    assert one.divergence_points == ()


def test_an_unknown_method_is_refused(cfg):
    with pytest.raises(ValueError, match="one-way"):
        perceive(np.zeros((64, 64, 3), np.uint8), cfg, method="sideways")


def _trace(start, path, end=None):
    stop = StopReason.CONNECTOR if end is not None else StopReason.LOST
    return Trace(start_connector=start, path=np.asarray(path, float), stop=stop, end_connector=end)


def test_a_lost_trace_triggers_where_it_stopped_against_the_nearest_other_trace(cfg):
    x = np.linspace(0, 400, 200)
    lost = _trace(0, np.stack([x[:100], np.full(100, 100.0)], axis=1))
    near = _trace(1, np.stack([x, np.full(200, 110.0)], axis=1), end=3)
    far = _trace(2, np.stack([x, np.full(200, 400.0)], axis=1), end=4)
    points = stop_triggers([lost, near, far], 6.0, cfg.divergence)
    assert len(points) == 1
    d = points[0]
    np.testing.assert_allclose(d.xy, lost.path[-1])
    assert d.traces == (0, 1) and d.kind is DivergenceKind.TANGENTIAL and d.density == 2
    # A lost trace with no other trace near its end gets no trigger: nothing to part it from.
    alone = stop_triggers([lost, far], 6.0, cfg.divergence)
    assert alone == []
