"""Divergence points: none where the picture is unambiguous, one at an ambiguous overlap, and
the right kind by local density."""

from __future__ import annotations

import json

import numpy as np

from app.evaluation.metric import resample_polyline
from app.perception.divergence import DivergenceKind, classify_points
from app.perception.pipeline import perceive
from app.perception.types import StopReason, Trace
from app.scenes.synthetic import render_paths
from tests.perception.conftest import hubs_for, spec, straight, wave

W, H, CW = 960, 540, 6.0


def _scene(paths, seed):
    return render_paths(paths, spec(W, H, CW), seed=seed, hubs=hubs_for(W, H, CW))


def _ends():
    hubs = hubs_for(W, H, CW)
    return hubs[0][2], hubs[1][0]


def test_only_steep_crossings_give_no_divergence_point_and_every_pair_resolved(cfg):
    x0, x1 = _ends()
    paths = [wave(x0, x1, H / 2 - 12, 130, 2.0), wave(x0, x1, H / 2 + 12, 130, 2.0, np.pi)]
    for seed in range(3):
        result = perceive(_scene(paths, seed).image, cfg)
        assert all(c.resolved for c in result.cables) and len(result.cables) == 2
        assert result.divergence_points == ()


def test_a_long_shallow_overlap_is_marked_tangential_where_the_cables_run_together(cfg):
    x0, x1 = _ends()
    # Two cables crossing at 4 degrees lie on each other for about 200 px in the middle.
    paths = [straight(x0, x1, H / 2, 2.0, -20.0), straight(x0, x1, H / 2, -2.0, 20.0)]
    for seed in range(3):
        result = perceive(_scene(paths, seed).image, cfg)
        points = result.divergence_points
        assert points, seed
        for d in points:
            assert d.kind is DivergenceKind.TANGENTIAL and d.density == 2
            # Where the two cables are still close together, not anywhere else.
            gaps = [np.min(np.linalg.norm(p - np.array(d.xy), axis=1)) for p in paths]
            assert max(gaps) < 4 * CW, (seed, d.xy)


def test_a_bundle_of_four_cables_is_a_cluster(cfg):
    x0, x1 = _ends()
    paths = [straight(x0, x1, H / 2, a, -45.0 + 30.0 * k) for k, a in enumerate((-4, -1.5, 1.5, 4))]
    dense = [resample_polyline(p) for p in paths]

    def in_bundle(xy) -> bool:  # at least three of the cables pass within 4 widths
        near = [np.min(np.linalg.norm(p - np.array(xy), axis=1)) < 4 * CW for p in dense]
        return sum(near) >= 3

    for seed in range(2):
        result = perceive(_scene(paths, seed).image, cfg)
        near_bundle = [d for d in result.divergence_points if in_bundle(d.xy)]
        assert near_bundle, seed
        assert all(d.kind is DivergenceKind.CLUSTER and d.density >= 3 for d in near_bundle)


def test_divergence_points_are_reported_once_and_written_to_traces_json(cfg):
    from app.output.traces_json import traces_document

    x0, x1 = _ends()
    paths = [straight(x0, x1, H / 2, 2.0, -20.0), straight(x0, x1, H / 2, -2.0, 20.0)]
    result = perceive(_scene(paths, 0).image, cfg)
    xy = np.array([d.xy for d in result.divergence_points])
    d = np.linalg.norm(xy[:, None] - xy[None], axis=2) + np.eye(len(xy)) * 1e9
    assert d.min() > cfg.divergence.merge_widths * result.cable_width_px
    doc = traces_document(result, "scene.png")
    assert [p["kind"] for p in doc["divergence_points"]] == [
        p.kind.value for p in result.divergence_points
    ]
    points = doc["divergence_points"]
    assert all(set(p) == {"xy", "kind", "density", "traces", "at_contact", "plan"} for p in points)
    assert not any(p["at_contact"] for p in points)  # contacts are off in the shipped config
    # Each point carries the plan for its kind (or says why there is none).
    wanted = {"tangential": "push", "cluster": "dilation"}
    for p in points:
        assert p["plan"]["kind"] in (wanted[p["kind"]], "none")
        if p["plan"]["kind"] == "none":
            assert p["plan"]["reason"]
    json.dumps(doc)  # plain JSON values throughout


def test_three_cables_at_a_point_are_a_crossing_to_push_four_a_cluster(cfg):
    """tau_c = 4 (perception.yaml): where three cables meet, the gripper pushes between two
    of them; only where all four of a tier-4 scene meet does it dilate. Each cable is traced
    from both ends, so each passes twice."""

    def traces_through(n: int) -> list[Trace]:
        out = []
        for k in range(n):
            a = np.radians(180.0 * k / n)
            line = np.outer(np.linspace(-300.0, 300.0, 201), [np.cos(a), np.sin(a)]) + 400.0
            out += [Trace(2 * k, line, StopReason.LOST, None)]
            out += [Trace(2 * k + 1, line[::-1].copy(), StopReason.LOST, None)]
        return out

    width = 8.0
    assert cfg.divergence.cluster_min_cables == 4
    for n, kind in ((2, DivergenceKind.TANGENTIAL), (3, DivergenceKind.TANGENTIAL)):
        (point,) = classify_points(
            [(np.array([400.0, 400.0]), 0, 2)], traces_through(n), width, cfg.divergence
        )
        assert point.density == n and point.kind is kind
    (point,) = classify_points(
        [(np.array([400.0, 400.0]), 0, 2)], traces_through(4), width, cfg.divergence
    )
    assert point.density == 4 and point.kind is DivergenceKind.CLUSTER
    # Far from where they meet, fewer cables pass within r: a crossing again.
    off = np.array([400.0, 400.0]) + 2 * cfg.divergence.density_radius_widths * width * np.array(
        [1.0, 0.0]
    )
    (point,) = classify_points([(off, 0, 2)], traces_through(4), width, cfg.divergence)
    assert point.density < 4 and point.kind is DivergenceKind.TANGENTIAL
