"""Tracing one picture's redraws side by side: the caller and worker processes at once.

Each redraw (:mod:`app.perception.redraws`) runs the whole pipeline on its own noisy copy of
the picture, independently of the others, so the draws of one picture can be traced at once,
one per CPU core. A :class:`DrawPool` of ``workers`` is the caller's process and
``workers - 1`` worker processes, started when the pool is made (so that their imports and
model loading run beside whatever the caller does next) and kept until it is closed: one pool
serves every step of an episode. The workers take jobs from the front, one at a time, the
caller from the back, so the caller works while a worker is still starting. The workers are
spawned, not forked, so nothing of the caller's (a pybullet connection, onnxruntime's
threads) is copied into them. With one worker there is no process: the draws run one after
another in the caller's.

Either way the answer is the same: each draw's noise comes from its number, and a draw is the
same computation in any process. A worker that dies (killed, out of memory) raises
:class:`DrawPoolError` in the caller; it never leaves the caller waiting.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

from app.config import RedrawConfig
from app.errors import TraceError

logger = logging.getLogger(__name__)

J = TypeVar("J")
R = TypeVar("R")


class DrawPoolError(TraceError):
    """A worker process tracing the redraws stopped before it answered."""


def _warm_up() -> None:
    # The pipeline's imports, in the worker, before the first picture arrives.
    import app.perception.pipeline  # noqa: F401


def _log_like_the_caller(level: int, fmt: str | None) -> None:
    """A worker's logging: the caller's level, and its format where it has one."""
    logging.basicConfig(level=level, format=fmt or logging.BASIC_FORMAT)


def _caller_logging() -> tuple[int, str | None]:
    root = logging.getLogger()
    formatter = root.handlers[0].formatter if root.handlers else None
    # the format string only: a handler's formatter may hold what cannot be pickled (a
    # terminal); logging has no public getter for it
    return root.getEffectiveLevel(), formatter._fmt if formatter is not None else None


class DrawPool:
    """The caller and ``workers - 1`` processes mapping a function over jobs (see the module
    docstring). ``workers`` is capped at the machine's CPU count; 1 (or less) means no
    process, and so does a caller that is itself a pool's daemonic worker (a bench's trial
    with ``--workers`` above 1): it may not start processes, and its pool keeps the cores busy
    already."""

    def __init__(self, workers: int) -> None:
        self.workers = max(1, min(int(workers), os.cpu_count() or 1))
        if multiprocessing.current_process().daemon:
            self.workers = 1
        self._executor: ProcessPoolExecutor | None = None
        if self.workers > 1:
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers - 1,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_log_like_the_caller,
                initargs=_caller_logging(),
            )
            for _ in range(self.workers - 1):
                self._executor.submit(_warm_up)
            logger.debug("draw pool: the caller and %d worker processes", self.workers - 1)

    @classmethod
    def for_redraws(cls, redraws: RedrawConfig, side_by_side: bool = True) -> DrawPool:
        """The pool for pictures traced with ``redraws``: ``redraws.workers`` where there are
        copies to trace and ``side_by_side`` allows, else no process."""
        return cls(redraws.workers if redraws.copies > 0 and side_by_side else 1)

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> list[R]:
        """``[fn(job) for job in jobs]``, the jobs shared between the caller and the workers.
        ``fn`` must be a module-level function; an exception it raises is raised here."""
        if self._executor is None or len(jobs) <= 1:
            return [fn(job) for job in jobs]
        results: dict[int, R] = {}
        running: dict[int, Future] = {}
        front, back = 0, len(jobs) - 1
        try:
            while front <= back or running:
                while len(running) < self.workers - 1 and front <= back:
                    running[front] = self._executor.submit(fn, jobs[front])
                    front += 1
                for i in [i for i, f in running.items() if f.done()]:
                    results[i] = running.pop(i).result()
                if front <= back:
                    results[back] = fn(jobs[back])  # the caller's share, from the back
                    back -= 1
                elif running:
                    wait(running.values(), return_when=FIRST_COMPLETED)
        except BrokenProcessPool as exc:
            self.close()
            raise DrawPoolError(
                "a process tracing the redraws stopped before it answered "
                "(killed or out of memory?); set redraws.workers: 1 to trace them in this one"
            ) from exc
        return [results[i] for i in range(len(jobs))]

    def close(self) -> None:
        """Stop the workers (idempotent); the pool then maps in the caller's process."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def __enter__(self) -> DrawPool:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


#: No worker process: the draws one after another in the caller's process.
IN_PROCESS = DrawPool(1)
