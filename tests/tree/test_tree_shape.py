"""The tree's shape is guarded by a golden text rendering: a change to it is a deliberate one
(update ``golden_tree.txt`` with it)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import py_trees

from app.tree.root import create_root

GOLDEN = Path(__file__).with_name("golden_tree.txt")


def test_the_tree_has_its_documented_shape(trace_cfg):
    text = py_trees.display.ascii_tree(create_root(trace_cfg))
    assert text.strip() == GOLDEN.read_text().strip()


def test_the_baseline_changes_only_the_trace_stage(trace_cfg):
    one_way = py_trees.display.ascii_tree(
        create_root(dataclasses.replace(trace_cfg, method="one-way"))
    )
    assert one_way.strip() == GOLDEN.read_text().strip().replace(
        "Bi-directional trace", "One-way trace"
    )
