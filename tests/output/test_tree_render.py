"""The behaviour tree for people: text with statuses, dot text graphviz can read, and the files."""

from __future__ import annotations

import logging
import shutil
import stat

import py_trees
import pydot
import pytest

from app.output import tree_render
from app.output.tree_render import tree_dot, tree_text, write_tree_files

# pydot's dot parser calls pyparsing names that pyparsing 3.3 deprecates; not ours to fix.
pytestmark = pytest.mark.filterwarnings("ignore:.*deprecated.*:DeprecationWarning")


@pytest.fixture(autouse=True)
def _clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def small_tree() -> py_trees.behaviour.Behaviour:
    choose = py_trees.composites.Selector(
        "Choose: push or dilate",
        memory=False,
        children=[
            py_trees.behaviours.Failure('Push "tangential"'),
            py_trees.behaviours.Success("Dilate <cluster>"),
        ],
    )
    return py_trees.composites.Sequence(
        "Episode",
        memory=True,
        children=[
            py_trees.behaviours.Success("Observe"),
            choose,
            py_trees.decorators.Inverter("Not done", py_trees.behaviours.Failure("Done?")),
            py_trees.behaviours.Success("Observe"),  # a repeated name
        ],
    )


def names(root) -> list[str]:
    return [node.name for node in root.iterate()]


def test_text_tree_shows_statuses_only_after_a_tick_and_when_asked():
    root = small_tree()
    before = tree_text(root)
    assert "✓" not in before and "✕" not in before
    root.tick_once()
    after = tree_text(root)
    for name in names(root):
        assert name in after
    assert "✓" in after and "✕" in after
    observe_line = next(line for line in after.splitlines() if "Observe" in line)
    assert "✓" in observe_line
    failed_line = next(line for line in after.splitlines() if 'Push "tangential"' in line)
    assert "✕" in failed_line
    bare = tree_text(root, show_status=False)
    assert "✓" not in bare and "Episode" in bare


def test_dot_names_every_behaviour_and_parses_back():
    root = small_tree()
    root.tick_once()
    text = tree_dot(root)
    graphs = pydot.graph_from_dot_data(text)
    assert graphs and len(graphs) == 1
    graph = graphs[0]
    nodes = [n for n in graph.get_nodes() if n.get_name() not in {"graph", "node", "edge"}]
    # One node per behaviour (the repeated name too) and one edge per parent-child link.
    assert len(nodes) == len(names(root))
    assert len(graph.get_edges()) == len(names(root)) - 1
    labels = " ".join(n.get_label() for n in nodes)
    for name in set(names(root)):
        escaped = name.replace('"', '\\"')
        assert escaped in labels, name
    # Colour by status and shape by type.
    by_label = {n.get_label().strip('"').split("\\n")[0]: n for n in nodes}
    assert by_label["Episode"].get_shape() == "box"
    assert by_label["Choose: push or dilate"].get_shape() == "octagon"
    assert by_label["Not done"].get_shape() == "hexagon"
    assert by_label["Observe"].get_shape() == "ellipse"
    success = tree_render.STATUS_FILL[py_trees.common.Status.SUCCESS]
    failure = tree_render.STATUS_FILL[py_trees.common.Status.FAILURE]
    assert by_label["Dilate <cluster>"].get_fillcolor().strip('"') == success
    assert by_label['Push \\"tangential\\"'].get_fillcolor().strip('"') == failure


def test_write_tree_files_without_graphviz_writes_dot_and_text(tmp_path, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    root = small_tree()
    root.tick_once()
    out = tmp_path / "run" / "tree"
    written = write_tree_files(root, out)
    assert sorted(p.name for p in written) == ["tree.dot", "tree.txt"]
    assert not (out / "tree.svg").exists() and not (out / "tree.png").exists()
    assert pydot.graph_from_dot_data((out / "tree.dot").read_text(encoding="utf-8"))
    assert "✓" in (out / "tree.txt").read_text(encoding="utf-8")


def _fake_dot(tmp_path, body: str) -> str:
    exe = tmp_path / "fake_dot"
    exe.write_text("#!/bin/sh\n" + body + "\n")
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return str(exe)


@pytest.mark.skipif(shutil.which("sh") is None, reason="needs a POSIX shell")
def test_write_tree_files_with_graphviz_adds_svg_and_png(tmp_path, monkeypatch):
    # The fake dot writes its input to the file after -o: "$2" is the .dot, "$4" the output.
    exe = _fake_dot(tmp_path, 'cp "$2" "$4"')
    monkeypatch.setattr(shutil, "which", lambda name: exe if name == "dot" else None)
    written = write_tree_files(small_tree(), tmp_path / "out", stem="episode")
    assert [p.name for p in written] == [
        "episode.dot",
        "episode.txt",
        "episode.svg",
        "episode.png",
    ]


@pytest.mark.skipif(shutil.which("sh") is None, reason="needs a POSIX shell")
def test_a_failing_graphviz_is_a_warning_not_an_error(tmp_path, monkeypatch, caplog):
    exe = _fake_dot(tmp_path, 'echo "Error: syntax error in line 3" >&2; exit 1')
    monkeypatch.setattr(shutil, "which", lambda name: exe if name == "dot" else None)
    with caplog.at_level(logging.WARNING, logger=tree_render.__name__):
        written = write_tree_files(small_tree(), tmp_path)
    assert sorted(p.name for p in written) == ["tree.dot", "tree.txt"]
    assert "syntax error in line 3" in caplog.text
    assert not (tmp_path / "tree.svg").exists()
