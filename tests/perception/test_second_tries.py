"""Second tries (app/perception/second_tries.py): at a divergence point, the other branch,
traced, and kept only when the answer is more consistent with it."""

from __future__ import annotations

import dataclasses
import json
import math

import cv2
import numpy as np
import pytest

from app.output.traces_json import traces_document
from app.perception.connectors import arrival_labels, hub_label_image
from app.perception.junction_model import load_junction_model
from app.perception.pipeline import perceive
from app.perception.second_tries import Consistency, other_branches, second_tries
from app.perception.segmentation import CableMask
from app.perception.tracer import CableTracer
from app.perception.types import Connector, Polarity, StopReason, Trace
from app.scenes.synthetic import render_paths, render_scene, tier_spec
from tests.perception.conftest import hubs_for, spec, straight

W = 6.0  # cable width, px


def _mask_with_fork(angle_deg: float) -> CableMask:
    """A straight cable along y = 100 and, from x = 200, a branch at ``angle_deg`` below it."""
    mask = np.zeros((220, 420), np.uint8)
    cv2.line(mask, (10, 100), (410, 100), 1, int(W))
    a = math.radians(angle_deg)
    cv2.line(mask, (200, 100), (int(200 + 180 * math.cos(a)), int(100 + 180 * math.sin(a))), 1, 6)
    grey = mask.astype(np.float32) * 100.0
    return CableMask(mask, 1.0, W, Polarity.LIGHT_ON_DARK, 1.0, 100.0, grey)


def _straight_path(x0: float, x1: float, y: float = 100.0) -> np.ndarray:
    x = np.arange(x0, x1 + 1e-9, 3.0)
    return np.stack([x, np.full_like(x, y)], axis=1)


@pytest.mark.parametrize("angle", [30.0, 45.0, 70.0])
def test_the_other_branch_at_a_fork_is_found_and_the_one_taken_is_not(second_cfg, angle):
    seg = _mask_with_fork(angle)
    path = _straight_path(20.0, 380.0)  # went straight on at the fork
    k = int(np.argmin(np.abs(path[:, 0] - 200.0)))
    found = other_branches(seg, path, k, second_cfg)
    assert len(found) == 1
    assert abs(math.degrees(found[0]) - angle) < 10.0


def test_a_lone_cable_has_no_other_branch(second_cfg):
    mask = np.zeros((220, 420), np.uint8)
    cv2.line(mask, (10, 100), (410, 100), 1, int(W))
    seg = CableMask(mask, 1.0, W, Polarity.LIGHT_ON_DARK, 1.0, 100.0, mask.astype(np.float32))
    path = _straight_path(20.0, 380.0)
    assert other_branches(seg, path, 60, second_cfg) == []


@pytest.fixture(scope="module")
def second_cfg(cfg):
    """The shipped settings, switched on (they are off by default), every trace tried."""
    return dataclasses.replace(cfg.second_tries, passes=3, connector_ends_too=True)


def _on(cfg, **changes):
    tries = dataclasses.replace(cfg.second_tries, passes=3, connector_ends_too=True)
    return dataclasses.replace(cfg, second_tries=dataclasses.replace(tries, **changes))


class _StubTracer:
    """Answers each second try with a trace that ends at connector ``ends[n]``, n = the try."""

    def __init__(self, ends):
        self.ends = list(ends)
        self.calls: list[float] = []

    def trace_on(self, connector, at_xy, heading):
        self.calls.append(heading)
        end = self.ends[len(self.calls) - 1]
        ahead = np.array([math.cos(heading), math.sin(heading)])
        tail = np.asarray(at_xy) + ahead * np.arange(1, 40)[:, None] * 3.0
        path = np.concatenate([_straight_path(20.0, at_xy[0]), tail])
        return Trace(connector.id, path, StopReason.CONNECTOR, end)


def _fork_answer(stop: StopReason = StopReason.LOST):
    """Two traces on the fork: trace 0 went straight on (and stopped for ``stop``), trace 1
    ends at connector 0."""
    seg = _mask_with_fork(40.0)
    connectors = [Connector(i, (10.0 + 10 * i, 100.0), 0.0, None, 1.0) for i in range(3)]
    end = 2 if stop is StopReason.CONNECTOR else None
    straight = Trace(0, _straight_path(20.0, 380.0), stop, end)
    other = Trace(1, _straight_path(20.0, 380.0)[::-1].copy(), StopReason.CONNECTOR, 0)
    return seg, connectors, [straight, other]


POINT = [((200.0, 100.0), (0, 1))]  # the fork, where traces 0 and 1 went apart


def _run(tracer, answer, consistency, cfg):
    """second_tries on ``answer`` (seg, connectors, traces) at the fork's point."""
    seg, connectors, traces = answer
    return second_tries(tracer, seg, connectors, traces, POINT, lambda a: [], consistency, cfg)


def _pairs(answer) -> int:
    ends = {t.start_connector: t.end_connector for t in answer}
    return sum(1 for a, b in ends.items() if b is not None and ends.get(b) == a) // 2


def test_a_second_try_that_explains_more_of_the_picture_is_kept(second_cfg):
    answer = _fork_answer()
    traces = answer[2]
    tracer = _StubTracer(ends=[1])  # along the branch, trace 0 now ends at connector 1

    def consistency(answer):
        # the branch is cable no trace covered: covered now
        return Consistency(_pairs(answer), 0.0 if answer[0].end_connector == 1 else 0.2)

    out, kept = _run(tracer, answer, consistency, second_cfg)
    assert len(kept) == 1 and kept[0].trace == 0
    assert kept[0].before == Consistency(0, 0.2) and kept[0].after == Consistency(1, 0.0)
    assert out[0].end_connector == 1 and out[1] is traces[1]
    assert abs(math.degrees(tracer.calls[0]) - 40.0) < 10.0  # it took the other branch


def test_more_pairs_alone_or_fewer_pairs_do_not_keep_a_try(second_cfg):
    """A try that pairs up but explains no more of the picture (two cables swapped at a
    crossing can do that), or one that explains more but breaks a pair, is dropped."""
    for before, after in (((0, 0.1), (1, 0.1)), ((1, 0.3), (0, 0.0))):
        answer = _fork_answer()
        tracer = _StubTracer(ends=[1, 1])
        values = iter([Consistency(*before), Consistency(*after), Consistency(*after)])
        out, kept = _run(tracer, answer, lambda a, values=values: next(values), second_cfg)
        assert kept == [] and out == answer[2] and tracer.calls


def test_a_trace_that_ended_at_a_connector_is_tried_only_when_asked_for(second_cfg):
    answer = _fork_answer(StopReason.CONNECTOR)

    def consistency(answer):
        return Consistency(_pairs(answer), 0.0 if answer[0].end_connector == 1 else 0.2)

    tracer = _StubTracer(ends=[1])
    failed_only = dataclasses.replace(second_cfg, connector_ends_too=False)
    out, kept = _run(tracer, answer, consistency, failed_only)
    assert kept == [] and tracer.calls == []
    out, kept = _run(tracer, answer, consistency, second_cfg)
    assert len(kept) == 1 and out[0].end_connector == 1


def test_a_try_that_ends_worse_than_the_trace_did_is_dropped(second_cfg):
    """Back at its own hub where the trace had reached another hub's connector: dropped,
    however much more of the picture it would explain."""
    answer = _fork_answer(StopReason.CONNECTOR)

    class BackHome(_StubTracer):
        def trace_on(self, connector, at_xy, heading):
            t = super().trace_on(connector, at_xy, heading)
            return Trace(t.start_connector, t.path, StopReason.OWN_HUB, 1)

    def consistency(a):  # the try would cover all the cable left untraced
        return Consistency(_pairs(a), 0.2 if a[0] is answer[2][0] else 0.0)

    out, kept = _run(BackHome(ends=[1]), answer, consistency, second_cfg)
    assert kept == [] and out == answer[2]
    out, kept = _run(_StubTracer(ends=[1]), answer, consistency, second_cfg)
    assert len(kept) == 1  # the same try, ending at a connector, is kept


def test_second_tries_are_off_by_default(cfg, scenes):
    assert cfg.second_tries.passes == 0
    assert perceive(scenes[0].image, cfg).second_tries == ()


def test_no_second_tries_with_passes_zero(second_cfg):
    answer = _fork_answer()
    tracer = _StubTracer(ends=[1])
    off = dataclasses.replace(second_cfg, passes=0)
    out, kept = _run(tracer, answer, lambda a: Consistency(_pairs(a), 0.0), off)
    assert kept == [] and out == answer[2] and tracer.calls == []


def test_the_tracer_turned_onto_the_other_branch_follows_it_to_its_connector(cfg):
    """The real tracer at a 1080p scale (cables 12 px wide, traced at about half scale): a
    trace that went straight through a crossing, turned there onto the other cable, goes on
    along that cable to its connector; not turned, it is the trace itself."""
    w, h, u = 1920, 1080, 12.0
    hubs = hubs_for(w, h, u)
    x0, x1 = hubs[0][2], hubs[1][0]
    paths = [straight(x0, x1, h / 2, 12.0, -4 * u), straight(x0, x1, h / 2, -12.0, 4 * u)]
    scene = render_paths(paths, spec(w, h, u), seed=2, hubs=hubs)
    result = perceive(scene.image, cfg)
    seg = result.segmentation
    tracer = CableTracer(
        seg,
        result.connectors,
        hub_label_image(seg, list(result.hubs)),
        arrival_labels(seg, result.connectors, cfg.tracer.arrive_radius_widths),
        cfg.tracer,
        load_junction_model(cfg.tracer),
    )
    assert seg.scale < 0.8
    for trace, connector in zip(result.traces, result.connectors, strict=True):
        again = tracer.trace_on(connector, None, 0.0)
        assert again.end_connector == trace.end_connector
        assert np.array_equal(again.path, trace.path)
    # the trace from the left end of the first cable; the other cable at the crossing
    first = min(result.connectors, key=lambda c: (c.xy[0], abs(c.xy[1] - paths[0][0][1])))
    trace = result.traces[first.id]
    crossing = np.array([(x0 + x1) / 2, h / 2])
    k = int(np.argmin(np.linalg.norm(trace.path - crossing, axis=1)))
    other = math.radians(-12.0) if trace.path[k + 20][1] > trace.path[k][1] else math.radians(12.0)
    turned = tracer.trace_on(first, tuple(trace.path[k]), other)
    assert turned.end_connector is not None and turned.end_connector != trace.end_connector
    far = turned.path[-1]
    assert far[0] > w / 2 and np.linalg.norm(far - trace.path[-1]) > 4 * u


@pytest.fixture(scope="module")
def scenes():
    return [
        render_scene(tier_spec(t, width=960, height=540), seed=s)
        for t, s in ((2, 3), (3, 1), (4, 2))
    ]


@pytest.mark.parametrize("connector_ends_too", [False, True])
def test_on_generated_scenes_every_kept_try_explains_more_and_keeps_the_pairs(
    cfg, scenes, connector_ends_too
):
    off = _on(cfg, passes=0)
    cfg = _on(cfg, connector_ends_too=connector_ends_too)
    gain = cfg.second_tries.untraced_gain
    for scene in scenes:
        plain, tried = perceive(scene.image, off), perceive(scene.image, cfg)
        assert plain.second_tries == ()
        for t in tried.second_tries:
            assert t.after.agreeing >= t.before.agreeing
            assert t.after.untraced_share <= t.before.untraced_share - gain
        if tried.second_tries:
            first, last = tried.second_tries[0].before, tried.second_tries[-1].after
            assert first.untraced_share == pytest.approx(plain.untraced.share)
            assert tried.untraced.share == pytest.approx(last.untraced_share)
            assert tried.untraced.share < plain.untraced.share
        else:
            assert [t.end_connector for t in tried.traces] == [
                t.end_connector for t in plain.traces
            ]
        doc = json.loads(json.dumps(traces_document(tried, "x.png")))
        assert len(doc["second_tries"]) == len(tried.second_tries)


def test_some_generated_scene_keeps_a_second_try(cfg, scenes):
    """The stage is not idle: on these scenes at least one try is kept (every trace tried)."""
    kept = [t for s in scenes for t in perceive(s.image, _on(cfg)).second_tries]
    assert kept
