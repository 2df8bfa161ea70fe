"""Behaviours get their handles from the tree's setup, and say clearly what is missing."""

from __future__ import annotations

import py_trees
import pytest

from app.backends.fake_backend import FakeBackend
from app.robot.kinematics import ARMS
from app.tree.root import create_root
from behaviors.handles import MissingHandleError
from tests.skills.conftest import AffineProjection


def test_setup_without_a_backend_names_what_is_missing(trace_cfg, kin):
    tree = py_trees.trees.BehaviourTree(create_root(trace_cfg))
    with pytest.raises(MissingHandleError, match="backend"):
        tree.setup(kinematics=kin, projection=AffineProjection())


def test_an_ungated_backend_is_refused(trace_cfg, kin):
    tree = py_trees.trees.BehaviourTree(create_root(trace_cfg))
    raw = FakeBackend({a: kin.arm_joints(a) for a in ARMS})
    with pytest.raises(MissingHandleError, match="safety gate"):
        tree.setup(backend=raw, kinematics=kin, projection=AffineProjection())
