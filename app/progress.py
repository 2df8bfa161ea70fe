"""A progress bar on stderr for the long commands (only when stderr is a terminal)."""

from __future__ import annotations

import sys


def show_progress(done: int, total: int, label: str) -> None:
    """Draw ``label [####....] done/total`` in place; a newline once done == total."""
    if not sys.stderr.isatty():
        return
    width = 30
    filled = int(width * done / max(total, 1))
    sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()
