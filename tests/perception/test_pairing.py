"""Reciprocal pairing: a resolved pair is reported once; every other trace from its start."""

from __future__ import annotations

import numpy as np

from app.evaluation.ground_truth import SceneGroundTruth
from app.evaluation.metric import score_scene
from app.perception.pairing import merge_pair_paths, pair_traces, path_agreement
from app.perception.pipeline import perceive
from app.perception.types import StopReason, Trace
from app.scenes.synthetic import tier_spec
from app.scenes.tint import render_look

AGREE = 4.0


def _trace(start: int, end: int | None, n: int = 5) -> Trace:
    path = np.stack([np.arange(n, dtype=float) + 10 * start, np.zeros(n)], axis=1)
    stop = StopReason.CONNECTOR if end is not None else StopReason.LOST
    return Trace(start_connector=start, path=path, stop=stop, end_connector=end)


def test_reciprocal_traces_make_one_resolved_cable():
    cables = pair_traces([_trace(0, 1), _trace(1, 0)], AGREE)
    assert len(cables) == 1
    (cable,) = cables
    assert cable.resolved and cable.connectors == (0, 1) and cable.traces == (0, 1)
    assert np.array_equal(cable.path[0], _trace(0, 1).path[0])
    assert np.array_equal(cable.path[-1], _trace(1, 0).path[0])  # ends at the partner


def test_many_to_one_and_early_stops_are_unresolved_and_all_reported():
    traces = [_trace(0, 2), _trace(1, 2), _trace(2, 1), _trace(3, None)]
    cables = pair_traces(traces, AGREE)
    resolved = [c for c in cables if c.resolved]
    assert [c.connectors for c in resolved] == [(1, 2)]
    unresolved = sorted(c.connectors[0] for c in cables if not c.resolved)
    assert unresolved == [0, 3]  # each from its own start connector


def test_odd_connector_out_is_reported_unresolved():
    cables = pair_traces([_trace(0, 1), _trace(1, 0), _trace(2, None)], AGREE)
    assert [(c.connectors, c.resolved) for c in cables] == [((0, 1), True), ((2, None), False)]


def test_no_traces_no_cables():
    assert pair_traces([], AGREE) == []


def _loop_cable(n: int = 3000) -> np.ndarray:
    """A cable that crosses itself twice (a prolate cycloid: two loops), ~3000 px long."""
    theta = np.linspace(np.pi, 5 * np.pi, n)
    return np.stack([100 + 95 * theta - 150 * np.sin(theta), 300 - 150 * np.cos(theta)], axis=1)


def _sampled(true: np.ndarray, step: float, rng: np.random.Generator, noise: float) -> np.ndarray:
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(true, axis=0), axis=1))])
    s = np.arange(0.0, arc[-1], step)
    pts = np.stack([np.interp(s, arc, true[:, 0]), np.interp(s, arc, true[:, 1])], axis=1)
    return pts + rng.normal(0.0, noise, pts.shape)


def _dist_to(path: np.ndarray, true: np.ndarray) -> np.ndarray:
    return np.min(np.linalg.norm(path[:, None, :] - true[None, :, :], axis=2), axis=1)


def test_a_resolved_pair_is_one_path_from_connector_to_connector_nearer_the_cable():
    rng = np.random.default_rng(3)
    true = _loop_cable()
    a = _sampled(true, 7.0, rng, 1.2)[:-2]  # stops short of the far connector
    b = _sampled(true[::-1], 6.0, rng, 1.2)[:-1]
    a[0], b[0] = true[0], true[-1]
    merged = merge_pair_paths(a, b, agree_px=5.0)
    assert np.array_equal(merged[0], true[0]) and np.array_equal(merged[-1], true[-1])
    steps = np.linalg.norm(np.diff(merged, axis=0), axis=1)
    assert steps.max() < 14.0
    assert _dist_to(merged, true).max() < 5.0  # never matched to a loop's other pass
    arc = np.cumsum(steps)[-1]
    true_len = np.linalg.norm(np.diff(true, axis=0), axis=1).sum()
    assert abs(arc - true_len) < 0.05 * true_len
    # The midline of two noisy traces lies nearer the cable than either trace.
    assert _dist_to(merged, true).mean() < 0.85 * min(
        _dist_to(a, true).mean(), _dist_to(b, true).mean()
    )


def test_a_pair_that_disagrees_keeps_the_first_trace_where_they_differ():
    a = np.stack([np.arange(0.0, 300.0, 5.0), np.zeros(60)], axis=1)
    b = a[::-1].copy()
    b[20:40, 1] += 30.0  # the second trace wanders off in the middle
    merged = merge_pair_paths(a, b, agree_px=4.0)
    assert np.allclose(merged[:, 1], 0.0)
    assert np.array_equal(merged[-1], b[0])


def _line_trace(start: int, end: int, path: np.ndarray) -> Trace:
    return Trace(start_connector=start, path=path, stop=StopReason.CONNECTOR, end_connector=end)


def test_traces_that_meet_by_different_ways_are_not_a_pair():
    """Both end at each other's connectors; the second runs 30 px off the first's line for a
    third of the way (it left the cable and came back onto it)."""
    a = np.stack([np.arange(0.0, 300.0, 5.0), np.zeros(60)], axis=1)
    b = a[::-1].copy()
    assert path_agreement(a, b, 4.0) == 1.0
    both = pair_traces([_line_trace(0, 1, a), _line_trace(1, 0, b)], 4.0, min_agreement=0.95)
    assert [(c.connectors, c.resolved) for c in both] == [((0, 1), True)]
    b[20:40, 1] += 30.0
    assert abs(path_agreement(a, b, 4.0) - 40 / 60) < 1e-9
    apart = pair_traces([_line_trace(0, 1, a), _line_trace(1, 0, b)], 4.0, min_agreement=0.95)
    # Both reported on their own, each from its own connector.
    assert [(c.connectors, c.resolved) for c in apart] == [((0, 1), False), ((1, 0), False)]
    assert np.array_equal(apart[1].path, b)
    # The ends alone (the paper's rule) pair them.
    ends_only = pair_traces([_line_trace(0, 1, a), _line_trace(1, 0, b)], 4.0)
    assert [c.resolved for c in ends_only] == [True]


def test_path_agreement_of_an_empty_path_is_zero():
    a = np.stack([np.arange(0.0, 50.0, 5.0), np.zeros(10)], axis=1)
    assert path_agreement(a, np.zeros((0, 2)), 4.0) == 0.0


def test_a_resolved_pair_of_the_pipeline_is_two_traces_on_one_line(cfg):
    """On generated tier-2 scenes (960x540) where two traces meet each other's connectors by
    different ways: the pipeline resolves no such pair, and reporting the two traces on their
    own scores no less than the pair would (each counts from its own end)."""
    need = cfg.divergence.pair_agreement
    assert need > 0.0
    fewer = 0
    for seed in (0, 1, 4):
        image, truth = render_look(tier_spec(2, 960, 540), seed, None)
        gt = SceneGroundTruth.from_dict(truth)
        result = perceive(image, cfg)
        agree_px = cfg.divergence.overlap_widths * result.cable_width_px
        for cable in result.cables:
            if cable.resolved:
                a, b = (result.traces[i].path for i in cable.traces)
                assert path_agreement(a, b, agree_px) >= need
        ends_only = pair_traces(result.traces, agree_px)
        fewer += sum(c.resolved for c in ends_only) - sum(c.resolved for c in result.cables)
        score = score_scene(gt, [c.path for c in result.cables]).percent_correct
        assert score >= score_scene(gt, [c.path for c in ends_only]).percent_correct - 1e-9
    assert fewer >= 1  # the rule did part traces that the ends alone would pair
