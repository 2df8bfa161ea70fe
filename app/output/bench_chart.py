"""The benchmark for people: ``bench.md`` (a Markdown table, the paper's columns) and
``bench.png`` (a bar chart drawn with OpenCV) from a ``bench.json`` dict (CONTRACTS.md §4)."""

from __future__ import annotations

import logging
import re
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from app.errors import TraceError

logger = logging.getLogger(__name__)

# Bar colours, BGR (OpenCV's order): initial a light grey-blue, final a strong blue.
INITIAL_BGR = (200, 170, 150)
FINAL_BGR = (200, 110, 40)
GRID_BGR = (225, 225, 225)
AXIS_BGR = (60, 60, 60)
TEXT_BGR = (30, 30, 30)
FONT = cv2.FONT_HERSHEY_SIMPLEX


def tier_sort_key(tier: str) -> tuple[int, float, str]:
    """Numeric tiers first, in number order ("1" < "2" < "10"), then the others ("stress6",
    "stress8") by their trailing number, then by name."""
    tier = str(tier)
    if tier.isdigit():
        return (0, float(int(tier)), tier)
    m = re.search(r"(\d+(?:\.\d+)?)$", tier)
    return (1, float(m.group(1)) if m else float("inf"), tier)


def sorted_tiers(bench: dict) -> list[tuple[str, dict]]:
    """The bench's ``(tier, row)`` pairs in display order (see ``tier_sort_key``)."""
    tiers = bench.get("tiers") or {}
    return [(str(k), tiers[k] or {}) for k in sorted(tiers, key=tier_sort_key)]


def _f(value: Any, digits: int = 1) -> str:
    if value is None:
        return "–"
    try:
        return f"{float(value):.{digits}f}"
    except (TypeError, ValueError):
        return _md(value)


def _md(value: Any) -> str:
    return str(value).replace("|", "\\|").replace("\n", " ")


def _mean_std(mean: Any, std: Any) -> str:
    if mean is None:
        return "–"
    return _f(mean) if std is None else f"{_f(mean)} ± {_f(std)}"


def bench_markdown(bench: dict) -> str:
    """A Markdown table of ``bench`` (CONTRACTS.md §4), one row per tier, numeric tiers first:
    tier, trials, initial % (± std where the bench has it), final % ± std, the mean of each
    trial's best step (its highest percent at any step, where the bench has it), episodes with every
    cable correct, declutter / dilation / push per trial, crossings and tangential crossings
    per scene, perception seconds per cable, wall seconds per episode, trials that ended
    resolved (of those, with a wrong pair), failed trials."""
    head = (
        f"**TRACE bench**: method `{_md(bench.get('method', '?'))}`, "
        f"clutter `{_md(bench.get('clutter', '?'))}`, seed {_md(bench.get('seed', '?'))}, "
        f"{_md(bench.get('per_tier', '?'))} trials per tier"
    )
    cols = [
        "tier",
        "trials",
        "initial %",
        "final %",
        "best step %",
        "all correct",
        "declutter",
        "dilation",
        "push",
        "crossings",
        "tangential",
        "perception s/cable",
        "wall s/episode",
        "ended resolved (a pair wrong)",
        "ended explained",
        "failed",
    ]
    lines = [
        head,
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "|".join(["---"] + ["---:"] * (len(cols) - 1)) + "|",
    ]
    for tier, row in sorted_tiers(bench):
        prims = row.get("primitives") or {}
        trials = row.get("trials")
        all_correct = row.get("all_correct")
        ac = "–" if all_correct is None else _md(all_correct)
        if all_correct is not None and trials is not None:
            ac = f"{_md(all_correct)}/{_md(trials)}"
        cells = [
            _md(tier),
            "–" if trials is None else _md(trials),
            _mean_std(row.get("initial_mean"), row.get("initial_std")),
            _mean_std(row.get("final_mean"), row.get("final_std")),
            _f(row.get("best_step_mean")),
            ac,
            _f(prims.get("declutter")),
            _f(prims.get("dilation")),
            _f(prims.get("push")),
            _f(row.get("crossings_mean")),
            _f(row.get("tangential_mean")),
            _f(row.get("perception_s_per_cable"), 2),
            _f(row.get("episode_wall_s")),
            _resolved_ends(row),
            "–" if row.get("explained_ends") is None else _md(row.get("explained_ends")),
            "–" if row.get("failed_trials") is None else _md(row.get("failed_trials")),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if not bench.get("tiers"):
        lines.append("| (no tiers) |" + " |" * (len(cols) - 1))
    return "\n".join(lines) + "\n"


def _resolved_ends(row: dict) -> str:
    """ "k (w)": trials that ended resolved, and of those the ones with a wrong pair; "–" for a
    bench that did not count them."""
    ends, wrong = row.get("resolved_ends"), row.get("resolved_ends_wrong")
    if ends is None:
        return "–"
    return f"{_md(ends)} ({_md(wrong if wrong is not None else '–')})"


def _ascii(text: Any) -> str:
    """OpenCV's Hershey fonts draw ASCII only."""
    return str(text).replace("±", "+/-").encode("ascii", "replace").decode("ascii")


def _text(img, text, org, scale=0.5, colour=TEXT_BGR, thick=1, anchor="left") -> None:
    text = _ascii(text)
    (w, _h), _ = cv2.getTextSize(text, FONT, scale, thick)
    x, y = org
    if anchor == "center":
        x -= w // 2
    elif anchor == "right":
        x -= w
    cv2.putText(img, text, (int(x), int(y)), FONT, scale, colour, thick, cv2.LINE_AA)


def _value(row: dict, key: str) -> float | None:
    v = row.get(key)
    try:
        return None if v is None else float(v)
    except (TypeError, ValueError):
        return None


def render_bench_chart(bench: dict, width: int = 1000, height: int = 600) -> np.ndarray:
    """The bar chart as a BGR image: per tier an initial and a final bar (percent of cable
    length correct, 0-100 % on the y axis), the final's std as an error bar."""
    img = np.full((height, width, 3), 255, np.uint8)
    left, right, top, bottom = 70, 20, 80, 60
    x0, x1 = left, width - right
    y0, y1 = height - bottom, top  # y0 is 0 %, y1 is 100 %
    plot_h = y0 - y1

    def y_of(pct: float) -> int:
        return int(round(y0 - max(0.0, min(100.0, pct)) / 100.0 * plot_h))

    title = (
        f"TRACE bench: method {bench.get('method', '?')}, clutter {bench.get('clutter', '?')}"
        f" ({bench.get('per_tier', '?')} trials per tier, seed {bench.get('seed', '?')})"
    )
    _text(img, title, (width // 2, 32), 0.7, thick=2, anchor="center")
    # Grid and y labels.
    for pct in range(0, 101, 10):
        y = y_of(pct)
        cv2.line(img, (x0, y), (x1, y), GRID_BGR if pct else AXIS_BGR, 1)
        if pct % 20 == 0:
            _text(img, f"{pct} %", (x0 - 8, y + 5), 0.45, anchor="right")
    cv2.line(img, (x0, y0), (x0, y1), AXIS_BGR, 1)
    _text(img, "cable length correct", (12, y1 - 14), 0.45)

    tiers = sorted_tiers(bench)
    if not tiers:
        _text(img, "no tiers in this bench", ((x0 + x1) // 2, (y0 + y1) // 2), 0.7, anchor="center")
    group_w = (x1 - x0) / max(1, len(tiers))
    bar_w = max(4, min(70, int(group_w * 0.32)))
    gap = max(2, bar_w // 8)
    for i, (tier, row) in enumerate(tiers):
        cx = x0 + group_w * (i + 0.5)
        label = f"tier {tier}" if tier.isdigit() else tier
        _text(img, label, (cx, y0 + 22), 0.5, anchor="center")
        trials = row.get("trials")
        if trials is not None:
            _text(img, f"n={trials}", (cx, y0 + 42), 0.4, (110, 110, 110), anchor="center")
        bars = (("initial_mean", INITIAL_BGR), ("final_mean", FINAL_BGR))
        for j, (key, colour) in enumerate(bars):
            bx0 = int(round(cx - gap / 2 - bar_w)) if j == 0 else int(round(cx + gap / 2))
            bx1 = bx0 + bar_w - 1
            bcx = (bx0 + bx1) // 2
            v = _value(row, key)
            if v is None:
                _text(img, "n/a", (bcx, y0 - 6), 0.4, anchor="center")
                continue
            yt = y_of(v)
            if yt < y0:
                cv2.rectangle(img, (bx0, yt), (bx1, y0 - 1), colour, -1)
            label_y = yt - 6
            if j == 1:
                std = _value(row, "final_std")
                if std:
                    ya, yb = y_of(v + std), y_of(v - std)
                    cap = max(3, bar_w // 4)
                    cv2.line(img, (bcx, ya), (bcx, yb), AXIS_BGR, 2)
                    cv2.line(img, (bcx - cap, ya), (bcx + cap, ya), AXIS_BGR, 2)
                    cv2.line(img, (bcx - cap, yb), (bcx + cap, yb), AXIS_BGR, 2)
                    label_y = min(label_y, ya - 6)
            _text(img, f"{v:.1f}", (bcx, max(y1 - 4, label_y)), 0.4, anchor="center")
    # Legend, top right.
    items = (("initial", INITIAL_BGR), ("final (error bar: std)", FINAL_BGR))
    widths = [cv2.getTextSize(name, FONT, 0.45, 1)[0][0] + 16 for name, _ in items]
    sx, ly = x1 - sum(widths) - 20 * (len(items) - 1), 56
    for (name, colour), w in zip(items, widths, strict=True):
        cv2.rectangle(img, (sx, ly - 10), (sx + 11, ly + 1), colour, -1)
        _text(img, name, (sx + 16, ly), 0.45)
        sx += w + 20
    return img


def write_bench_chart(bench: dict, path: Path) -> Path:
    """Draw ``bench``'s chart (see ``render_bench_chart``) and write it as a PNG at ``path``."""
    path = Path(path)
    img = render_bench_chart(bench)
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise TraceError(f"could not encode the bench chart for {path}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(buf.tobytes())
    except OSError as exc:
        raise TraceError(f"could not write the bench chart {path}: {exc}") from exc
    logger.info("wrote the bench chart %s", path)
    return path
