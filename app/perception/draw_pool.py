"""Worker processes that trace one picture's redraws side by side.

Each redraw (:mod:`app.perception.redraws`) runs the whole pipeline on its own noisy copy of
the picture, independently of the others, so the draws of one picture can be traced at once,
one per CPU core. A :class:`DrawPool` of ``workers`` processes is started when it is made (so
that their imports and model loading overlap whatever the caller does next) and kept until it
is closed: one pool serves every step of an episode. The processes are spawned, not forked,
so nothing of the caller's (a pybullet connection, onnxruntime's threads) is copied into them.
With one worker there is no process: the draws run one after another in the caller's.

Either way the answer is the same: each draw's noise comes from its number, and a draw is the
same computation in any process. A worker that dies (killed, out of memory) raises
:class:`DrawPoolError` in the caller; it never leaves the caller waiting.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

from app.errors import TraceError

logger = logging.getLogger(__name__)

J = TypeVar("J")
R = TypeVar("R")


class DrawPoolError(TraceError):
    """A worker process tracing the redraws stopped before it answered."""


def _warm_up() -> None:
    # The pipeline's imports, in the worker, before the first picture arrives.
    import app.perception.pipeline  # noqa: F401


class DrawPool:
    """``workers`` processes mapping a function over jobs, in order (see the module docstring).
    ``workers`` is capped at the machine's CPU count; 1 (or less) means no process."""

    def __init__(self, workers: int) -> None:
        self.workers = max(1, min(int(workers), os.cpu_count() or 1))
        self._executor: ProcessPoolExecutor | None = None
        if self.workers > 1:
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=multiprocessing.get_context("spawn")
            )
            for _ in range(self.workers):
                self._executor.submit(_warm_up)
            logger.debug("draw pool: %d worker processes", self.workers)

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> list[R]:
        """``[fn(job) for job in jobs]``, the jobs shared among the workers. ``fn`` must be a
        module-level function; an exception it raises is raised here."""
        if self._executor is None or len(jobs) <= 1:
            return [fn(job) for job in jobs]
        try:
            return list(self._executor.map(fn, jobs))
        except BrokenProcessPool as exc:
            self.close()
            raise DrawPoolError(
                "a process tracing the redraws stopped before it answered "
                "(killed or out of memory?); set redraws.workers: 1 to trace them in this one"
            ) from exc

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
