"""pybullet, imported without the build-time banner its C library prints.

Every module of the simulated cell imports pybullet from here, so that a command's output (and
its one-line errors) is not mixed with that banner.
"""

from __future__ import annotations

import os
import sys


def _import_quietly():
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "w") as devnull:
            for fd in saved:
                os.dup2(devnull.fileno(), fd)
            import pybullet
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
    return pybullet


p = _import_quietly()

__all__ = ["p"]
