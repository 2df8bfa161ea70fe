"""The draw pool (app/perception/draw_pool.py): a picture's redraws traced side by side in
worker processes give the answer traced one after another gives; a worker that fails or dies
is reported, never waited for."""

from __future__ import annotations

import dataclasses
import multiprocessing
import operator
import os
import time

import numpy as np
import pytest

from app.perception.draw_pool import IN_PROCESS, DrawPool, DrawPoolError
from app.perception.pipeline import perceive
from app.scenes.synthetic import render_scene, tier_spec

needs_two_cores = pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one CPU core")


@pytest.fixture(scope="module")
def pool():
    with DrawPool(2) as p:
        yield p


def test_one_worker_or_fewer_means_no_process_and_the_count_is_capped_at_the_cores():
    for workers in (-3, 0, 1):
        serial = DrawPool(workers)
        assert serial.workers == 1 and serial._executor is None
        assert serial.map(operator.neg, [1, 2]) == [-1, -2]
    assert IN_PROCESS.workers == 1
    with DrawPool(10_000) as many:
        assert many.workers == (os.cpu_count() or 1)


def _workers_of_a_pool_made_here(_: int) -> int:
    return DrawPool(2).workers


@needs_two_cores
def test_a_pool_made_in_a_daemonic_worker_starts_no_process():
    """A bench's trials run in a multiprocessing pool's daemonic workers, which may not start
    processes: their draw pools trace in the trial's own process."""
    with multiprocessing.get_context("spawn").Pool(1) as trials:
        assert trials.map(_workers_of_a_pool_made_here, [0]) == [1]


@needs_two_cores
def test_the_workers_answer_in_the_jobs_order_and_raise_what_a_job_raises(pool):
    assert pool.workers == 2
    assert pool.map(operator.neg, list(range(20))) == [-k for k in range(20)]
    # the caller and the worker process both take jobs
    assert len(set(pool.map(_pid_after, [0.05] * 12))) == 2
    with pytest.raises(ValueError):
        pool.map(int, ["1", "two", "3"])
    assert pool.map(abs, [-4, 5]) == [4, 5]  # a job's exception leaves the pool usable


def _pid_after(seconds: float) -> int:
    """The process a job ran in, after a short wait (so that no one process takes them all)."""
    time.sleep(seconds)
    return os.getpid()


def _exit_unless_in(pid: int) -> int:
    """Kills the worker process it runs in; returns in the process ``pid``."""
    if os.getpid() != pid:
        os._exit(3)
    return pid


@needs_two_cores
def test_a_worker_that_dies_is_an_error_not_a_wait():
    with DrawPool(2) as doomed:
        with pytest.raises(DrawPoolError, match=r"redraws\.workers: 1"):
            doomed.map(_exit_unless_in, [os.getpid()] * 4)
        # closed by the failure: what it maps now runs here
        assert doomed.map(operator.neg, [1, 2]) == [-1, -2]


@needs_two_cores
@pytest.mark.parametrize("polarity", ["light_on_dark", "dark_on_light"])
def test_draws_traced_side_by_side_give_the_answer_traced_one_after_another(cfg, pool, polarity):
    scene = render_scene(tier_spec(3, width=960, height=540, polarity=polarity), seed=11)
    on = dataclasses.replace(cfg, redraws=dataclasses.replace(cfg.redraws, copies=3))
    here = perceive(scene.image, on)
    there = perceive(scene.image, on, draws=pool)
    assert len(there.draw_untraced_shares) == 4 and len(there.draw_disagreements) == 4
    assert there.draw == here.draw
    assert there.draw_untraced_shares == here.draw_untraced_shares
    assert there.draw_disagreements == here.draw_disagreements
    for a, b in zip(here.traces, there.traces, strict=True):
        assert a.start_connector == b.start_connector and np.array_equal(a.path, b.path)
    assert [c.connectors for c in here.cables] == [c.connectors for c in there.cables]
    assert [p.xy for p in here.divergence_points] == [p.xy for p in there.divergence_points]
