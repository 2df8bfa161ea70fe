"""argparse value types the command lines share, and their output folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.errors import TraceError


def _whole_number(text: str, minimum: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} a whole number, got {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{what} {minimum} or more, got {value}")
    return value


def seed_arg(text: str) -> int:
    """A random seed: a whole number from 0 (numpy's generators take no negative seeds)."""
    return _whole_number(text, 0, "a seed is")


def count_or_none_arg(text: str) -> int:
    """A count that may be 0 (none of these things)."""
    return _whole_number(text, 0, "must be")


def count_arg(text: str) -> int:
    """A count of things (scenes, trials, workers): a whole number from 1."""
    return _whole_number(text, 1, "must be")


def share_arg(text: str) -> float:
    """A share or strength from 0 to 1."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number from 0 to 1, got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a number from 0 to 1, got {value}")
    return value


def output_folder(arg: str | None, default: Path) -> Path:
    """The folder ``--out`` names (``default`` without it), made now: one that cannot be made
    is a TraceError before any work is done."""
    out = Path(arg) if arg else default
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise TraceError(f"{out}: cannot create the output folder ({exc.strerror})") from exc
    return out
