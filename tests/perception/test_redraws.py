"""Redraws (app/perception/redraws.py): the answer drawn again from noisy copies of the image,
the draw that leaves the least cable untraced kept."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from app.output.traces_json import traces_document
from app.perception.pipeline import perceive
from app.perception.redraws import copy_seed, kept_draw, noisy_copy
from app.scenes.synthetic import render_scene, tier_spec


def _with_copies(cfg, copies: int):
    return dataclasses.replace(cfg, redraws=dataclasses.replace(cfg.redraws, copies=copies))


@pytest.fixture(scope="module")
def scene():
    # A tier-2 scene whose plain answer leaves some cable untraced, so that the draws differ.
    return render_scene(tier_spec(2, width=960, height=540), seed=3)


def test_a_noisy_copy_is_seeded_small_and_keeps_the_image_type():
    image = np.full((40, 60, 3), 250, np.uint8)
    a, b = noisy_copy(image, 2.0, 7), noisy_copy(image, 2.0, 7)
    assert a.dtype == np.uint8 and a.shape == image.shape
    assert np.array_equal(a, b) and not np.array_equal(a, noisy_copy(image, 2.0, 8))
    diff = a.astype(int) - image
    assert diff.max() <= 5 and 1.0 < diff.std() < 3.0  # clipped at 255, about 2 grey levels
    deep = noisy_copy(np.full((8, 8), 60000, np.uint16), 2.0, 1)
    assert deep.dtype == np.uint16 and abs(int(deep.mean()) - 60000) < 3


def test_the_least_untraced_draw_is_kept_and_the_earliest_on_a_tie():
    assert kept_draw([0.05, 0.01, 0.03]) == 1
    assert kept_draw([0.02, 0.01, 0.01]) == 1
    assert kept_draw([0.0, 0.0, 0.0]) == 0  # the image itself
    with pytest.raises(ValueError):
        kept_draw([])


def test_of_tied_draws_the_one_with_the_fewest_backward_disagreements_is_kept():
    shares, counts = [0.0, 0.0, 0.004, 0.02], [5, 3, 1, 0]
    assert kept_draw(shares, counts) == 1  # exact ties only: draws 0 and 1
    assert kept_draw(shares, counts, tie_share=0.005) == 2  # draw 2 is within 0.5% too
    assert kept_draw(shares, counts, tie_share=0.05) == 3
    assert kept_draw(shares, [2, 2, 1, 0], tie_share=0.0) == 0  # then the earliest
    assert kept_draw([0.003, 0.001], [1, 1], tie_share=0.005) == 1  # then the least share
    assert kept_draw(shares, None, tie_share=0.005) == 0  # no counts: the least share
    with pytest.raises(ValueError):
        kept_draw(shares, [1, 2])
    assert len({copy_seed(0, c) for c in (1, 2, 3)} | {copy_seed(1, c) for c in (1, 2, 3)}) == 6


def test_without_copies_the_answer_is_the_image_s_own(cfg, scene):
    assert cfg.redraws.copies == 0  # off by default
    result = perceive(scene.image, cfg)
    assert result.draw == 0 and result.draw_untraced_shares == ()
    assert "redraws" not in traces_document(result, "scene.png")


def test_with_copies_the_kept_draw_is_the_least_untraced_and_repeats(cfg, scene):
    plain = perceive(scene.image, cfg)
    on = _with_copies(cfg, 3)
    result = perceive(scene.image, on)
    shares = result.draw_untraced_shares
    assert len(shares) == 4
    assert shares[0] == pytest.approx(plain.untraced.share)  # draw 0 is the image itself
    counts = result.draw_disagreements
    assert len(counts) == 4  # the guide is on: every draw was checked backwards
    assert result.draw == kept_draw(shares, counts, on.redraws.tie_share)
    assert result.untraced.share <= min(shares) + on.redraws.tie_share
    # in this scene a copy explains more of the cable than the image's own answer does
    assert result.draw != 0 and result.untraced.share < plain.untraced.share
    again = perceive(scene.image, on)
    assert again.draw == result.draw and again.draw_untraced_shares == shares
    assert again.draw_disagreements == counts
    assert all(
        np.array_equal(a.path, b.path) for a, b in zip(again.traces, result.traces, strict=True)
    )
    doc = json.loads(json.dumps(traces_document(result, "scene.png")))
    assert doc["redraws"]["kept"] == result.draw
    assert len(doc["redraws"]["untraced_shares"]) == 4
    assert doc["redraws"]["backward_disagreements"] == list(counts)
    # the time is that of every draw
    assert result.timing_s["total"] > 2.0 * plain.timing_s["tracing"]


def test_another_seed_adds_other_noise(cfg, scene):
    """The copies' noise comes from the config's seed: another seed, other copies (the image's
    own draw is the same)."""
    seeds = [copy_seed(s, c) for s in (0, 1) for c in (1, 2)]
    images = [noisy_copy(scene.image, cfg.redraws.noise_grey_levels, k) for k in seeds]
    assert not any(np.array_equal(images[0], other) for other in images[1:])
    a = perceive(scene.image, _with_copies(cfg, 1))
    other = dataclasses.replace(cfg.redraws, copies=1, seed=cfg.redraws.seed + 1)
    b = perceive(scene.image, dataclasses.replace(cfg, redraws=other))
    assert a.draw_untraced_shares[0] == b.draw_untraced_shares[0]


def test_without_the_backward_check_the_least_untraced_draw_is_kept(cfg, scene):
    off = _with_copies(cfg, 2)
    off = dataclasses.replace(off, redraws=dataclasses.replace(off.redraws, backward_check=False))
    result = perceive(scene.image, off)
    assert result.draw_disagreements == ()
    assert result.draw == kept_draw(result.draw_untraced_shares, None, off.redraws.tie_share)
    assert "backward_disagreements" not in traces_document(result, "scene.png")["redraws"]
