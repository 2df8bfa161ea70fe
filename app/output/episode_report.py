"""The episode report: one self-contained HTML file (``report.html``) a person opens to follow a
closed-loop episode step by step.

It holds everything it shows: images are embedded as base64 data URIs (downscaled to at most
``MAX_WIDTH_PX`` wide; a PNG that would still be over ``MAX_PNG_BYTES`` at zlib's fastest
level is embedded as a JPEG: a rendered scene's sensor noise keeps it at several times that at
any level, and the slow levels took 0.3 s an image to find so),
the CSS is inline, and there are no scripts and no links outside the page (click an image to
enlarge it: CSS only). All text from the episode is HTML-escaped.

The ``episode`` dict is the one the episode runner saves as ``episode.json`` (paths relative to
the run folder); see ``write_report``.
"""

from __future__ import annotations

import base64
import html
import logging
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from app.errors import TraceError

logger = logging.getLogger(__name__)

MAX_WIDTH_PX = 1280
MAX_PNG_BYTES = 300_000
JPEG_QUALITY = 85


class EpisodeReportError(TraceError):
    """The episode cannot be reported: a file it names is missing or unreadable."""


class MissingEpisodeFileError(EpisodeReportError, FileNotFoundError):
    """A file the episode names (an image, the tree picture) is not in the run folder."""


def _esc(value: Any) -> str:
    return html.escape("" if value is None else str(value), quote=True)


def _num(value: Any, fmt: str = "{:.1f}", none: str = "–") -> str:
    if value is None:
        return none
    try:
        return fmt.format(float(value))
    except (TypeError, ValueError):
        return _esc(value)


def _pct(value: Any) -> str:
    return _num(value, "{:.1f} %", "n/a (no ground truth)")


def _share(value: Any) -> str:
    """A 0..1 share as a percent ("–" when the step has none)."""
    return _num(100 * value if isinstance(value, (int, float)) else value, "{:.1f} %")


def _xy(value: Any) -> str:
    try:
        x, y = value
        return f"({float(x):.0f}, {float(y):.0f})"
    except (TypeError, ValueError):
        return "–" if value is None else _esc(value)


def _list(value: Any) -> str:
    if value is None:
        return "–"
    if isinstance(value, list | tuple):
        return ", ".join(_esc(v) for v in value) or "–"
    return _esc(value)


def _resolve(run_dir: Path, rel: str, what: str) -> Path:
    path = run_dir / rel
    if not path.is_file():
        raise MissingEpisodeFileError(
            f"episode report: {what} is missing: {path} "
            f"(named as {rel!r} in the episode, relative to {run_dir})"
        )
    return path


def _image_data_uri(path: Path, what: str) -> tuple[str, int, int]:
    """(data URI, width, height) of the image at ``path`` as it will be shown."""
    raw = path.read_bytes()
    if path.suffix.lower() == ".svg":
        return "data:image/svg+xml;base64," + base64.b64encode(raw).decode("ascii"), 0, 0
    image = cv2.imdecode(np.frombuffer(raw, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise EpisodeReportError(f"episode report: {what} is not a readable image: {path}")
    h, w = image.shape[:2]
    is_png = raw[:8] == b"\x89PNG\r\n\x1a\n"
    is_jpeg = raw[:3] == b"\xff\xd8\xff"
    if w <= MAX_WIDTH_PX and ((is_png and len(raw) <= MAX_PNG_BYTES) or is_jpeg):
        mime = "image/png" if is_png else "image/jpeg"
        return f"data:{mime};base64," + base64.b64encode(raw).decode("ascii"), w, h
    if w > MAX_WIDTH_PX:
        scale = MAX_WIDTH_PX / w
        image = cv2.resize(
            image, (MAX_WIDTH_PX, max(1, round(h * scale))), interpolation=cv2.INTER_AREA
        )
        h, w = image.shape[:2]
    data = b""
    mime = "image/jpeg"
    if not is_jpeg:
        ok, buf = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        if ok and buf.size <= MAX_PNG_BYTES:
            data, mime = buf.tobytes(), "image/png"
    if not data:
        ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            raise EpisodeReportError(f"episode report: could not re-encode {what}: {path}")
        data = buf.tobytes()
    return f"data:{mime};base64," + base64.b64encode(data).decode("ascii"), w, h


CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:0;
 background:#f4f5f7;color:#1d2330;line-height:1.4}
main{max-width:1400px;margin:0 auto;padding:16px 24px 48px}
h1{font-size:1.5em;margin:.4em 0}h2{font-size:1.2em;margin:1.2em 0 .4em}
h3{font-size:1em;margin:.9em 0 .3em}
section.step{background:#fff;border:1px solid #d8dbe2;border-radius:8px;padding:8px 16px 16px;
 margin:16px 0}
table{border-collapse:collapse;margin:.3em 0;font-size:.92em}
th,td{border:1px solid #d8dbe2;padding:3px 8px;text-align:left;vertical-align:top}
th{background:#eef0f4;font-weight:600}
td.n{text-align:right;font-variant-numeric:tabular-nums}
.cards{display:flex;flex-wrap:wrap;gap:16px;align-items:flex-start}
.pics{display:flex;flex-wrap:wrap;gap:12px}
figure{margin:0;flex:1 1 420px;max-width:calc(50% - 6px);min-width:280px}
figcaption{font-size:.85em;color:#556;margin-top:2px}
figure img{width:100%;height:auto;border:1px solid #ccd;cursor:zoom-in;display:block}
input.zoom{display:none}
input.zoom:checked+label{position:fixed;inset:0;z-index:10;background:rgba(10,12,20,.9);
 display:flex;align-items:center;justify-content:center;cursor:zoom-out}
input.zoom:checked+label img{width:auto;max-width:98vw;max-height:96vh;border:0;cursor:zoom-out}
pre{background:#1d2330;color:#e8eaf0;padding:10px 12px;border-radius:6px;overflow:auto;
 font-size:.85em;line-height:1.3}
.badge{display:inline-block;padding:1px 8px;border-radius:10px;font-size:.85em;
 font-weight:600;background:#dde}
.ok{background:#c9f0c9;color:#145214}.bad{background:#f8cccc;color:#7a1010}
.warn{background:#ffe9a8;color:#6b4d00}
.muted{color:#667}
.bar{display:inline-block;height:10px;background:#2f6fd0;border-radius:2px;vertical-align:middle}
.treepic img{max-width:100%;height:auto;background:#fff;border:1px solid #ccd}
a{color:#2456a8}
"""


class _Zoom:
    """Numbers the click-to-enlarge checkboxes so each image has its own."""

    def __init__(self) -> None:
        self.n = 0

    def img(self, uri: str, alt: str, w: int, h: int) -> str:
        self.n += 1
        key = f"zoom{self.n}"
        size = f' width="{w}" height="{h}"' if w and h else ""
        return (
            f'<input type="checkbox" class="zoom" id="{key}">'
            f'<label for="{key}"><img src="{uri}" alt="{_esc(alt)}"{size}></label>'
        )


def _outcome_badge(outcome: Any) -> str:
    word = str(outcome or "").lower()
    cls = "ok" if word in {"success", "succeeded", "resolved"} else "bad"
    if word in {"", "none", "skipped", "cancelled", "running"}:
        cls = "warn"
    return f'<span class="badge {cls}">{_esc(outcome or "none")}</span>'


def _kv_table(rows: list[tuple[str, str]]) -> str:
    body = "".join(f"<tr><th>{_esc(k)}</th><td>{v}</td></tr>" for k, v in rows)
    return f"<table>{body}</table>"


def _header(episode: dict) -> str:
    scene = episode.get("scene") or {}
    final = episode.get("final") or {}
    scene_rows = [(str(k), _esc(v)) for k, v in scene.items()]
    prims = final.get("primitives") or {}
    prim_text = ", ".join(f"{_esc(k)} {_esc(v)}" for k, v in prims.items()) or "none"
    total = sum(v for v in prims.values() if isinstance(v, int | float))
    if prims:
        prim_text += f" (total {_esc(total)})"
    all_correct = final.get("all_correct")
    ac = {True: '<span class="badge ok">yes</span>', False: '<span class="badge bad">no</span>'}
    ended = final.get("ended")
    ended_cls = "ok" if ended == "resolved" else "warn"
    end_html = f'<span class="badge {ended_cls}">{_esc(ended or "unknown")}</span>'
    if final.get("end_message"):
        end_html += f" {_esc(final['end_message'])}"
    final_rows = [
        ("initial percent correct", _pct(final.get("initial_percent"))),
        ("final percent correct", _pct(final.get("final_percent"))),
        ("every cable correct", ac.get(all_correct, _esc(all_correct) or "–")),
        ("primitives", prim_text),
        ("steps", _esc(final.get("steps", len(episode.get("steps") or [])))),
        ("wall time", _num(final.get("wall_s"), "{:.1f} s")),
        ("how it ended", end_html),
    ]
    out = ['<div class="cards">']
    if scene_rows:
        out.append(f"<div><h2>Scene</h2>{_kv_table(scene_rows)}</div>")
    out.append(f"<div><h2>Result</h2>{_kv_table(final_rows)}</div>")
    out.append("</div>")
    return "".join(out)


def _overview(steps: list[dict]) -> str:
    if not steps:
        return '<p class="muted">The episode has no steps.</p>'
    rows = []
    for i, step in enumerate(steps):
        idx = step.get("index", i)
        pct = step.get("percent_correct")
        bar = ""
        if isinstance(pct, int | float):
            width = max(0.0, min(100.0, float(pct)))
            bar = f' <span class="bar" style="width:{width:.0f}px"></span>'
        action = step.get("action") or {}
        prim = _esc(action.get("primitive")) if action else '<span class="muted">none</span>'
        outcome = _outcome_badge(action.get("outcome")) if action else ""
        rows.append(
            f'<tr><td><a href="#step-{i}">step {_esc(idx)}</a></td>'
            f'<td class="n">{_pct(pct)}{bar}</td><td>{prim}</td><td>{outcome}</td>'
            f"<td>{_esc(action.get('why', '')) if action else ''}</td></tr>"
        )
    head = "<tr><th>step</th><th>percent correct</th><th>primitive</th><th>outcome</th>"
    head += "<th>why</th></tr>"
    return f"<h2>Steps</h2><table>{head}{''.join(rows)}</table>"


def _divergence_table(points: list[dict]) -> str:
    if not points:
        return '<p class="muted">No divergence points.</p>'
    head = "<tr><th>#</th><th>where (x, y)</th><th>kind</th><th>traces</th><th>plan</th></tr>"
    rows = "".join(
        f"<tr><td class='n'>{k}</td><td>{_xy(p.get('xy'))}</td><td>{_esc(p.get('kind'))}</td>"
        f"<td>{_list(p.get('traces'))}</td><td>{_esc(p.get('plan') or '–')}</td></tr>"
        for k, p in enumerate(points)
    )
    return f"<table>{head}{rows}</table>"


def _objects_table(objects: list[dict]) -> str:
    if not objects:
        return '<p class="muted">No objects on the cables.</p>'
    head = "<tr><th>object</th><th>occludes traces</th></tr>"
    rows = "".join(
        f"<tr><td>{_esc(o.get('id'))}</td><td>{_list(o.get('occludes'))}</td></tr>" for o in objects
    )
    return f"<table>{head}{rows}</table>"


def _action_block(action: dict | None) -> str:
    if not action:
        return '<p class="muted">No primitive ran in this step.</p>'
    rows = [
        ("primitive", f"<b>{_esc(action.get('primitive'))}</b>"),
        ("target (x, y)", _xy(action.get("target_xy"))),
        ("arm", _esc(action.get("arm") or "–")),
        ("why", _esc(action.get("why") or "–")),
        ("outcome", _outcome_badge(action.get("outcome"))),
    ]
    if action.get("message"):
        rows.append(("message", _esc(action["message"])))
    out = [_kv_table(rows)]
    tried = action.get("tried") or []
    if tried:
        head = "<tr><th>primitive</th><th>target (x, y)</th><th>why not</th></tr>"
        body = "".join(
            f"<tr><td>{_esc(t.get('primitive'))}</td><td>{_xy(t.get('target_xy'))}</td>"
            f"<td>{_esc(t.get('why_not'))}</td></tr>"
            for t in tried
        )
        out.append(f"<h3>Tried first, and why not</h3><table>{head}{body}</table>")
    else:
        out.append('<p class="muted">Nothing else was tried first.</p>')
    return "".join(out)


def _step_section(run_dir: Path, i: int, step: dict, zoom: _Zoom) -> str:
    idx = step.get("index", i)
    pics = []
    for key, caption in (("image", "camera image"), ("overlay", "traces overlay")):
        rel = step.get(key)
        if not rel:
            continue
        what = f"step {idx}'s {key} image"
        uri, w, h = _image_data_uri(_resolve(run_dir, rel, what), what)
        pics.append(
            f"<figure>{zoom.img(uri, f'step {idx} {caption}', w, h)}"
            f"<figcaption>{_esc(caption)} ({_esc(rel)})</figcaption></figure>"
        )
    stats = [
        ("percent correct", _pct(step.get("percent_correct"))),
        ("resolved pairs", _esc(step.get("resolved_pairs", "–"))),
        ("cables estimated", _esc(step.get("cables_estimated", "–"))),
        ("untraced cable", _share(step.get("untraced_share"))),
        ("perception", _num(step.get("perception_s"), "{:.2f} s")),
        ("motion (simulated)", _num(step.get("motion_sim_s"), "{:.2f} s")),
        ("wall time", _num(step.get("wall_s"), "{:.1f} s")),
    ]
    if step.get("traces"):
        stats.append(("traces file", _esc(step["traces"])))
    tree = step.get("tree")
    tree_html = (
        f"<h3>Tree after this step</h3><pre>{_esc(tree)}</pre>"
        if tree
        else '<p class="muted">No tree state was recorded for this step.</p>'
    )
    return (
        f'<section class="step" id="step-{i}"><h2>Step {_esc(idx)}</h2>'
        f'<div class="pics">{"".join(pics)}</div>'
        f'<div class="cards"><div><h3>Perception</h3>{_kv_table(stats)}</div>'
        f"<div><h3>Divergence points</h3>{_divergence_table(step.get('divergence_points') or [])}"
        f"</div><div><h3>Objects</h3>{_objects_table(step.get('objects') or [])}</div></div>"
        f"<h3>Action</h3>{_action_block(step.get('action'))}"
        f"{tree_html}</section>"
    )


def _tree_section(run_dir: Path, episode: dict, zoom: _Zoom) -> str:
    files = episode.get("tree_files") or {}
    names = ", ".join(f"{_esc(k)}: {_esc(v)}" for k, v in files.items())
    note = f'<p class="muted">Files: {names}</p>' if names else ""
    svg = files.get("svg")
    if svg:
        path = _resolve(run_dir, svg, "the tree picture (tree_files.svg)")
        uri, _, _ = _image_data_uri(path, "the tree picture")
        pic = zoom.img(uri, "behaviour tree", 0, 0)
        return f'<h2>Behaviour tree</h2><div class="treepic">{pic}</div>{note}'
    text = None
    txt = files.get("txt")
    if txt:
        path = run_dir / txt
        if path.is_file():
            text = path.read_text(encoding="utf-8", errors="replace")
        else:
            logger.warning("episode report: tree text %s is missing; showing the last step's", path)
    if text is None:
        steps = episode.get("steps") or []
        text = next((s.get("tree") for s in reversed(steps) if s.get("tree")), None)
    if not text:
        return ""
    return f"<h2>Behaviour tree</h2><pre>{_esc(text)}</pre>{note}"


def render_report(run_dir: Path, episode: dict) -> str:
    """The report's HTML text (see ``write_report``)."""
    run_dir = Path(run_dir)
    title = episode.get("title") or "TRACE episode"
    steps = episode.get("steps") or []
    zoom = _Zoom()
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_esc(title)}</title><style>{CSS}</style></head><body><main>",
        f"<h1>{_esc(title)}</h1>",
        _header(episode),
        _overview(steps),
        "".join(_step_section(run_dir, i, step, zoom) for i, step in enumerate(steps)),
        _tree_section(run_dir, episode, zoom),
        '<p class="muted">Click an image to enlarge it; click again to close.</p>',
        "</main></body></html>",
    ]
    return "\n".join(p for p in parts if p)


def write_report(run_dir: Path, episode: dict) -> Path:
    """Write ``run_dir / "report.html"`` for ``episode`` and return its path.

    ``episode`` is the dict the runner saves as ``episode.json``: ``title``, ``scene``,
    ``steps`` (each with ``image`` and ``overlay`` paths relative to ``run_dir``, its percent
    correct or null, divergence points, objects, the ``action`` that ran or null, with what was
    ``tried`` first, and the tree's text), ``final`` and ``tree_files``. A step's image, or the
    tree's SVG, that is named but missing raises ``MissingEpisodeFileError`` (a ``TraceError``
    and a ``FileNotFoundError``) naming the path.
    """
    run_dir = Path(run_dir)
    text = render_report(run_dir, episode)
    out = run_dir / "report.html"
    out.write_text(text, encoding="utf-8")
    logger.info("wrote the episode report %s (%.0f kB)", out, out.stat().st_size / 1000)
    return out
