"""The behaviour tree for people: as text (py_trees' unicode display, with each behaviour's
status), as a Graphviz dot description (shape by behaviour type, colour by status), and, where
graphviz's ``dot`` is installed, as SVG and PNG pictures.

The dot text is written here rather than by ``py_trees.display.dot_tree``: that one names the
graph's nodes by behaviour name (a ``:`` in a name reads as a port, a repeated name gets ``*``
appended) and does not colour by status. Here each node has its own id (``n0``, ``n1``, ... in
depth-first order) and the behaviour's name is only its label, so any name is safe.
"""

from __future__ import annotations

import logging
import shutil
import subprocess
from pathlib import Path

import py_trees

logger = logging.getLogger(__name__)

DOT_TIMEOUT_S = 30.0

# Fill colour per status: green success, red failure, amber running, grey not ticked (invalid).
STATUS_FILL = {
    py_trees.common.Status.SUCCESS: "#9be09b",
    py_trees.common.Status.FAILURE: "#f4a3a3",
    py_trees.common.Status.RUNNING: "#ffd966",
    py_trees.common.Status.INVALID: "#e6e6e6",
}


def tree_text(root: py_trees.behaviour.Behaviour, show_status: bool = True) -> str:
    """The tree as py_trees' unicode text display; with ``show_status``, each behaviour's status
    (and its feedback message) after the last tick."""
    return py_trees.display.unicode_tree(root, show_status=show_status)


def _kind(node: py_trees.behaviour.Behaviour) -> tuple[str, str]:
    """(shape, type word) for a behaviour."""
    if isinstance(node, py_trees.composites.Selector):
        return "octagon", "Selector"
    if isinstance(node, py_trees.composites.Sequence):
        return "box", "Sequence"
    if isinstance(node, py_trees.composites.Parallel):
        return "parallelogram", "Parallel"
    if isinstance(node, py_trees.decorators.Decorator):
        return "hexagon", type(node).__name__
    if isinstance(node, py_trees.composites.Composite):
        return "box", type(node).__name__
    return "ellipse", type(node).__name__


def _quote(text: str) -> str:
    """A dot double-quoted string: backslashes and quotes escaped, newlines kept as ``\\n``."""
    text = text.replace("\\", "\\\\").replace('"', '\\"')
    text = text.replace("\r\n", "\n").replace("\r", "\n").replace("\n", "\\n")
    return f'"{text}"'


def _short(text: str, limit: int = 48) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def tree_dot(root: py_trees.behaviour.Behaviour) -> str:
    """A Graphviz dot description of the tree: one node per behaviour, labelled with its name,
    its type (and ``memory`` for a composite that has it) and its status; sequences are boxes,
    selectors octagons, parallels parallelograms, decorators hexagons, leaves ellipses; the fill
    colour is the status (``STATUS_FILL``); the tip of the tree (where the last tick ended) has
    a thick border; the feedback message is the node's tooltip (and on the label, shortened)."""
    tip = root.tip()
    tip_id = tip.id if tip is not None else None
    lines = [
        "digraph behaviour_tree {",
        "  graph [ordering=out, rankdir=TB, nodesep=0.3, ranksep=0.4, fontname=Helvetica];",
        "  node [style=filled, fontname=Helvetica, fontsize=10, penwidth=1];",
        "  edge [arrowsize=0.6];",
    ]
    counter = 0

    def visit(node: py_trees.behaviour.Behaviour) -> str:
        nonlocal counter
        node_id = f"n{counter}"
        counter += 1
        shape, kind = _kind(node)
        if isinstance(node, py_trees.composites.Composite) and getattr(node, "memory", False):
            kind += ", memory"
        status = node.status
        status_word = "not ticked" if status == py_trees.common.Status.INVALID else status.value
        label = f"{node.name}\n({kind})\n{status_word}"
        message = node.feedback_message or ""
        if message:
            label += f"\n{_short(message)}"
        attrs = [
            f"label={_quote(label)}",
            f"shape={shape}",
            f'fillcolor="{STATUS_FILL.get(status, "#ffffff")}"',
            f"tooltip={_quote(message or node.name)}",
        ]
        if node.id == tip_id:
            attrs.append("penwidth=3")
        lines.append(f"  {node_id} [{', '.join(attrs)}];")
        for child in node.children:
            child_id = visit(child)
            lines.append(f"  {node_id} -> {child_id};")
        return node_id

    visit(root)
    lines.append("}")
    return "\n".join(lines) + "\n"


def _run_dot(dot_exe: str, dot_file: Path, fmt: str, out_file: Path) -> bool:
    """Render ``dot_file`` to ``out_file`` with graphviz; a failure is a logged warning."""
    cmd = [dot_exe, f"-T{fmt}", str(dot_file), "-o", str(out_file)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=DOT_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        logger.warning(
            "graphviz 'dot' took over %.0f s to draw %s; no %s written (the .dot and .txt are)",
            DOT_TIMEOUT_S,
            dot_file,
            fmt,
        )
        return False
    except OSError as exc:
        logger.warning("could not run graphviz 'dot' (%s): %s; no %s written", dot_exe, exc, fmt)
        return False
    if proc.returncode != 0 or not out_file.is_file():
        reason = _short(proc.stderr.strip() or f"exit status {proc.returncode}", 300)
        logger.warning("graphviz 'dot' failed to draw %s as %s: %s", dot_file, fmt, reason)
        out_file.unlink(missing_ok=True)
        return False
    return True


def write_tree_files(
    root: py_trees.behaviour.Behaviour, out_dir: Path, stem: str = "tree"
) -> list[Path]:
    """Write ``<stem>.dot`` and ``<stem>.txt`` (the text tree with statuses) into ``out_dir``,
    and ``<stem>.svg`` and ``<stem>.png`` where graphviz's ``dot`` is on the PATH. Returns the
    files written; a graphviz failure is logged as a warning and leaves its picture out."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dot_file = out_dir / f"{stem}.dot"
    txt_file = out_dir / f"{stem}.txt"
    dot_file.write_text(tree_dot(root), encoding="utf-8")
    txt_file.write_text(tree_text(root, show_status=True), encoding="utf-8")
    written = [dot_file, txt_file]
    dot_exe = shutil.which("dot")
    if dot_exe is None:
        logger.info("graphviz 'dot' not found on PATH: wrote %s and %s only", dot_file, txt_file)
        return written
    for fmt in ("svg", "png"):
        picture = out_dir / f"{stem}.{fmt}"
        if _run_dot(dot_exe, dot_file, fmt, picture):
            written.append(picture)
    return written
