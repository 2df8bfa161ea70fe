"""The TRACE behaviour tree: :func:`create_root` builds it, :mod:`app.tree.episode` runs it.

One pass of the tree is one step of an episode::

    TRACE step                      (sequence)
      Observe                       capture the image, arms out of view
      Bi-directional trace          perception: traces from every connector, pairs,
                                    divergence points and their plans, objects
      Terminate or act              (selector)
        Terminate check             all pairs resolved and consistent, the picture
                                    explained, or T_max
        Act                         (selector: the first option that runs a primitive)
          Declutter?                (sequence)
            Occlusion check         an object hides part of a cable
            Declutter or end        (selector)
              Declutter             pick it (and one more, by the other arm) and put it aside
              Terminate check again the same check, once the declutter found that no arm
                                    can take the objects left (they no longer hold the end
                                    back)
          Resolve divergence        (sequence)
            Classify                choose the point and plan its primitive
            Primitive               (selector)
              Cluster Dilation
              Divergence Push
          Nothing left to try       end the episode: nothing can be done

The runner ticks the tree until a pass ends, then starts the next pass, until the episode's end
(``/episode/end``) is written. With ``config.method == "one-way"`` the trace stage is the
ablation's baseline (one trace per cable, triggers where traces got lost). Every behaviour
gets the backend, the kinematics and the pixel <-> table projection through
``tree.setup(backend=..., kinematics=..., projection=...)``.
"""

from __future__ import annotations

import py_trees

from app.tree.tree_config import TraceConfig
from behaviors.bidirectional_trace import BidirectionalTrace
from behaviors.classify_divergence import ClassifyDivergence
from behaviors.declutter import Declutter
from behaviors.nothing_to_do import NothingToDo
from behaviors.observe import Observe
from behaviors.occlusion_check import OcclusionCheck
from behaviors.primitives import ClusterDilationBehaviour, DivergencePushBehaviour
from behaviors.terminate_check import TerminateCheck


def _trace_stage(config: TraceConfig) -> BidirectionalTrace:
    if config.method == "one-way":
        return BidirectionalTrace(config.step_perception, "one-way", name="One-way trace")
    return BidirectionalTrace(config.step_perception)


def create_root(config: TraceConfig) -> py_trees.behaviour.Behaviour:
    """The tree of one step (see the module docstring), built from ``config``."""
    tree_cfg, robot_cfg = config.tree, config.robot
    # A declutter that can take none of the objects marks them out of reach; the picture may
    # count as explained now, and then the step must not go on to push or dilate.
    declutter_or_end = py_trees.composites.Selector(
        "Declutter or end",
        memory=True,
        children=[
            Declutter(tree_cfg, robot_cfg),
            TerminateCheck(tree_cfg, name="Terminate check again"),
        ],
    )
    declutter = py_trees.composites.Sequence(
        "Declutter?", memory=True, children=[OcclusionCheck(), declutter_or_end]
    )
    primitive = py_trees.composites.Selector(
        "Primitive",
        memory=True,
        children=[
            ClusterDilationBehaviour(tree_cfg, robot_cfg),
            DivergencePushBehaviour(tree_cfg, robot_cfg),
        ],
    )
    resolve = py_trees.composites.Sequence(
        "Resolve divergence",
        memory=True,
        children=[ClassifyDivergence(tree_cfg, robot_cfg), primitive],
    )
    act = py_trees.composites.Selector(
        "Act", memory=True, children=[declutter, resolve, NothingToDo()]
    )
    finish_or_act = py_trees.composites.Selector(
        "Terminate or act", memory=True, children=[TerminateCheck(tree_cfg), act]
    )
    return py_trees.composites.Sequence(
        "TRACE step",
        memory=True,
        children=[Observe(), _trace_stage(config), finish_or_act],
    )
