"""Each behaviour alone, against the fake backend behind the gate, with the blackboard set up by
hand: what it reads, what it writes, and the status it returns."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import py_trees
import pytest
from py_trees.common import Access, Status

from app.backends.backend import BackendError
from app.backends.fake_backend import FakeBackend
from app.backends.gated_backend import GatedBackend
from app.perception.draw_pool import DrawPool
from app.perception.pipeline import perceive
from app.robot.kinematics import ARMS
from app.tree import keys
from app.tree.episode_state import ActionChoice, AttemptMemory, EndReason, Primitive
from behaviors.bidirectional_trace import BidirectionalTrace
from behaviors.classify_divergence import ClassifyDivergence
from behaviors.declutter import Declutter
from behaviors.nothing_to_do import NothingToDo
from behaviors.observe import Observe
from behaviors.occlusion_check import OcclusionCheck
from behaviors.primitives import ClusterDilationBehaviour, DivergencePushBehaviour
from behaviors.terminate_check import TerminateCheck
from tests.skills.conftest import AffineProjection


@pytest.fixture
def board():
    py_trees.blackboard.Blackboard.clear()
    client = py_trees.blackboard.Client(name="test")
    for key in keys.ALL:
        client.register_key(key=key, access=Access.WRITE)
    yield client
    py_trees.blackboard.Blackboard.clear()


@pytest.fixture
def fake(kin, steep_scene):
    return FakeBackend({a: kin.arm_joints(a) for a in ARMS}, image=steep_scene, timed=True)


@pytest.fixture
def handles(fake, kin, trace_cfg):
    return {
        "backend": GatedBackend(fake, kin, trace_cfg.robot),
        "kinematics": kin,
        "projection": AffineProjection(),
    }


def _ready(behaviour, handles):
    behaviour.setup(**handles)
    return behaviour


def _run(behaviour, fake, limit=20000):
    """Tick until the behaviour is done, the fake's clock advancing between ticks."""
    for _ in range(limit):
        behaviour.tick_once()
        if behaviour.status is not Status.RUNNING:
            return behaviour.status
        fake.step(0.02)
    raise AssertionError("the behaviour never finished")


def _perceived(board, image, trace_cfg, step=0):
    result = perceive(image, trace_cfg.perception)
    memory = AttemptMemory()
    memory.observe(result)
    board.set(keys.STEP, step)
    board.set(keys.IMAGE, image)
    board.set(keys.PERCEPTION, result)
    board.set(keys.MEMORY, memory)
    board.set(keys.CHOICE, None)
    board.set(keys.ACTION, None)
    return result


def test_observe_counts_steps_and_captures(board, handles, fake, steep_scene):
    observe = _ready(Observe(), handles)
    for step in (0, 1):
        observe.tick_once()
        assert observe.status is Status.SUCCESS
        assert board.get(keys.STEP) == step
        np.testing.assert_array_equal(board.get(keys.IMAGE), steep_scene)


def test_observe_ends_the_episode_when_the_camera_fails(board, handles, fake):
    def broken():
        raise BackendError("camera unplugged")

    fake.capture_image = broken
    observe = _ready(Observe(), handles)
    observe.tick_once()
    assert observe.status is Status.FAILURE
    end = board.get(keys.END)
    assert end.reason is EndReason.FAULT and "camera unplugged" in end.message


def test_bidirectional_trace_writes_the_perception_and_the_memory(board, trace_cfg, steep_scene):
    board.set(keys.IMAGE, steep_scene)
    trace = BidirectionalTrace(trace_cfg.perception)
    trace.tick_once()
    assert trace.status is Status.SUCCESS
    result = board.get(keys.PERCEPTION)
    assert len(result.traces) == 4 and isinstance(board.get(keys.MEMORY), AttemptMemory)


class _CountingPool(DrawPool):
    """In-process, counting the maps it is asked for."""

    def __init__(self) -> None:
        super().__init__(1)
        self.maps: list[int] = []

    def map(self, fn, jobs):
        self.maps.append(len(jobs))
        return super().map(fn, jobs)


def test_bidirectional_trace_draws_through_the_pool_the_tree_s_setup_hands_it(
    board, trace_cfg, steep_scene
):
    board.set(keys.IMAGE, steep_scene)
    two = dataclasses.replace(trace_cfg.perception.redraws, copies=2)
    trace = BidirectionalTrace(dataclasses.replace(trace_cfg.perception, redraws=two))
    pool = _CountingPool()
    trace.setup(draws=pool)
    trace.tick_once()
    assert trace.status is Status.SUCCESS
    assert pool.maps[0] == 3  # the image and its two copies, in one map
    assert len(board.get(keys.PERCEPTION).draw_untraced_shares) == 3


def test_terminate_check(board, trace_cfg, steep_scene, shallow_scene):
    check = TerminateCheck(trace_cfg.tree)
    _perceived(board, steep_scene, trace_cfg)
    check.tick_once()
    assert check.status is Status.SUCCESS
    assert board.get(keys.END).reason is EndReason.RESOLVED
    board.set(keys.END, None)
    _perceived(board, shallow_scene, trace_cfg, step=0)
    check.tick_once()
    assert check.status is Status.FAILURE and board.get(keys.END) is None
    board.set(keys.STEP, trace_cfg.tree.max_steps)
    check.tick_once()
    assert check.status is Status.SUCCESS and board.get(keys.END).reason is EndReason.T_MAX


def test_terminate_check_ends_where_the_traces_explain_the_picture(
    board, explained_cfg, shallow_scene, steep_scene
):
    """The shallow scene's pairs are not resolved, but every stretch of its cable lies on a
    trace: with the explained-picture end on, the episode ends there; with cable left
    untraced, or an object on a cable, or the rule off, the tree acts. The shipped end
    applies once the tree has acted (from step 1): at the first picture the tree acts."""
    assert explained_cfg.tree.explained_from_step == 1
    check = TerminateCheck(explained_cfg.tree)
    result = _perceived(board, shallow_scene, explained_cfg, step=1)
    assert len(result.paired_connectors) < len(result.connectors)
    assert result.untraced.share <= explained_cfg.tree.explained_max_untraced_share
    check.tick_once()
    end = board.get(keys.END)
    assert check.status is Status.SUCCESS and end.reason is EndReason.EXPLAINED
    assert "not in a resolved pair" in end.message
    # Resolved pairs still end it as resolved.
    board.set(keys.END, None)
    _perceived(board, steep_scene, explained_cfg)
    check.tick_once()
    assert board.get(keys.END).reason is EndReason.RESOLVED

    def acts(cfg, perception) -> bool:
        board.set(keys.END, None)
        board.set(keys.PERCEPTION, perception)
        TerminateCheck(cfg).tick_once()
        return board.get(keys.END) is None

    untraced = dataclasses.replace(result.untraced, share=0.03)
    assert acts(explained_cfg.tree, dataclasses.replace(result, untraced=untraced))
    off = dataclasses.replace(explained_cfg.tree, explained_max_untraced_share=0.0)
    assert acts(off, result)
    # At the first picture the shipped end waits for one primitive; from step 0 it ends there.
    board.set(keys.STEP, 0)
    assert acts(explained_cfg.tree, result)
    first = TerminateCheck(explained_cfg.tree)
    first.tick_once()
    assert first.status is Status.FAILURE and "applies from step 1 on" in first.feedback_message
    assert not acts(dataclasses.replace(explained_cfg.tree, explained_from_step=0), result)
    assert board.get(keys.END).reason is EndReason.EXPLAINED
    hidden = _perceived(board, _with_box(shallow_scene), explained_cfg, step=1)
    assert any(o.occludes for o in hidden.objects)
    assert hidden.untraced.share <= explained_cfg.tree.explained_max_untraced_share
    assert acts(explained_cfg.tree, hidden)
    # An object no declutter could take off earlier in the episode no longer holds the end
    # back, there or a little moved; one elsewhere still does.
    (box,) = [o for o in hidden.objects if o.occludes]
    memory = AttemptMemory()
    board.set(keys.MEMORY, memory)
    memory.untakeable.append((box.centre_xy[0] + 300.0, box.centre_xy[1]))
    assert acts(explained_cfg.tree, hidden)
    memory.untakeable.append((box.centre_xy[0] + 10.0, box.centre_xy[1] - 5.0))
    assert not acts(explained_cfg.tree, hidden)
    end = board.get(keys.END)
    assert end.reason is EndReason.EXPLAINED and "cannot be taken off" in end.message


def test_a_declutter_that_can_take_no_object_marks_them_untakeable(
    board, handles, fake, trace_cfg, steep_scene
):
    """Every occluding object refused (here: wider than the open gripper): the declutter does
    not run, says why, and the memory keeps where the objects lie for the explained end."""
    image = steep_scene.copy()
    cv2.rectangle(image, (430, 220), (560, 330), (200, 150, 140), -1)  # wider than the open gripper
    fake.show(image)
    result = _perceived(board, image, trace_cfg)
    occluding = [o for o in result.objects if o.occludes]
    assert occluding
    board.set(keys.OCCLUDING, occluding)
    declutter = _ready(Declutter(trace_cfg.tree, trace_cfg.robot), handles)
    assert _run(declutter, fake) is Status.FAILURE
    assert "the open gripper spans" in " ".join(r.why_not for r in board.get(keys.ACTION).refusals)
    untakeable = board.get(keys.MEMORY).untakeable
    assert untakeable and all(
        min(np.hypot(x - o.centre_xy[0], y - o.centre_xy[1]) for o in occluding) < 1.0
        for x, y in untakeable
    )


def _with_box(image):
    out = image.copy()
    cv2.rectangle(out, (460, 250), (500, 290), (200, 150, 140), -1)
    return out


def test_occlusion_check(board, trace_cfg, steep_scene):
    check = OcclusionCheck()
    _perceived(board, steep_scene, trace_cfg)
    check.tick_once()
    assert check.status is Status.FAILURE and board.get(keys.OCCLUDING) == ()
    _perceived(board, _with_box(steep_scene), trace_cfg)
    check.tick_once()
    assert check.status is Status.SUCCESS and board.get(keys.OCCLUDING)


def test_declutter_picks_the_object_and_records_it(board, handles, fake, trace_cfg, steep_scene):
    image = _with_box(steep_scene)
    result = _perceived(board, image, trace_cfg)
    board.set(keys.OCCLUDING, tuple(o for o in result.objects if o.occludes))
    declutter = _ready(Declutter(trace_cfg.tree, trace_cfg.robot), handles)
    assert _run(declutter, fake) is Status.SUCCESS
    action = board.get(keys.ACTION)
    assert action.primitive is Primitive.DECLUTTER and action.outcome.ok
    assert [c[1] for c in fake.gripper_commands[:3]] == [0.025, 0.0, 0.025]
    assert board.get(keys.MEMORY).count(Primitive.DECLUTTER) == 1


def _with_two_boxes(image):
    """Two boxes on the cables, 320 px apart across the image."""
    out = image.copy()
    cv2.rectangle(out, (380, 130), (420, 170), (200, 150, 140), -1)
    cv2.rectangle(out, (700, 215), (740, 255), (140, 170, 200), -1)
    return out


@pytest.mark.parametrize("both_at_once", [True, False])
def test_declutter_takes_two_objects_far_apart_with_both_arms_at_once(
    board, handles, fake, trace_cfg, steep_scene, both_at_once
):
    """On a backend that moves both arms together the two picks run as one bimanual plan;
    on one that cannot, one after the other. The image spans the table's middle here (0.7 mm
    a pixel, the boxes 11 cm either side of the robot's midline), so each arm has its own."""
    handles["projection"] = AffineProjection(0.0007, (0.55, 560 * 0.0007))
    fake.supports_bimanual = both_at_once
    result = _perceived(board, _with_two_boxes(steep_scene), trace_cfg)
    occluding = tuple(o for o in result.objects if o.occludes)
    assert len(occluding) == 2
    board.set(keys.OCCLUDING, occluding)
    declutter = _ready(Declutter(trace_cfg.tree, trace_cfg.robot), handles)
    assert _run(declutter, fake) is Status.SUCCESS
    action = board.get(keys.ACTION)
    assert action.primitive is Primitive.DECLUTTER and action.outcome.ok, action.outcome
    assert sorted({c[0] for c in fake.gripper_commands}) == ["left", "right"]
    assert board.get(keys.MEMORY).count(Primitive.DECLUTTER) == 2
    if both_at_once:
        assert action.arm == "both" and "at the same time by the" in action.why
        assert len(fake.bimanual_motions) >= 4 and fake.motions == []
    else:
        assert action.arm in ARMS and fake.bimanual_motions == []
        assert {m.arm for m in fake.motions} == set(ARMS)
        # the record names both objects, the second with the arm that took it
        (first,) = [o.id for o in occluding if tuple(o.centre_xy) == action.target_xy]
        (second,) = [o.id for o in occluding if o.id != first]
        other = "right" if action.arm == "left" else "left"
        assert action.why.startswith(f"object {first} hides part of trace(s)")
        assert action.why.endswith(f"; then object {second} by the {other} arm")


def test_classify_chooses_a_planned_push_or_fails(
    board, handles, trace_cfg, steep_scene, shallow_scene
):
    classify = _ready(ClassifyDivergence(trace_cfg.tree, trace_cfg.robot), handles)
    _perceived(board, steep_scene, trace_cfg)
    classify.tick_once()
    assert classify.status is Status.FAILURE and board.get(keys.CHOICE) is None
    _perceived(board, shallow_scene, trace_cfg)
    classify.tick_once()
    assert classify.status is Status.SUCCESS
    choice = board.get(keys.CHOICE)
    assert choice.primitive is Primitive.PUSH and choice.plan.ok and choice.why


def _push_choice(board, handles, trace_cfg, shallow_scene) -> ActionChoice:
    _perceived(board, shallow_scene, trace_cfg)
    classify = _ready(ClassifyDivergence(trace_cfg.tree, trace_cfg.robot), handles)
    classify.tick_once()
    return board.get(keys.CHOICE)


def test_the_push_behaviour_runs_the_chosen_push_without_blocking(
    board, handles, fake, trace_cfg, shallow_scene
):
    choice = _push_choice(board, handles, trace_cfg, shallow_scene)
    push = _ready(DivergencePushBehaviour(trace_cfg.tree, trace_cfg.robot), handles)
    push.tick_once()
    assert push.status is Status.RUNNING  # the first motion was sent; time has not moved yet
    assert _run(push, fake) is Status.SUCCESS
    assert fake.motions == list(choice.plan.trajectories)
    action = board.get(keys.ACTION)
    assert action.primitive is Primitive.PUSH and action.outcome.ok and action.motion_s > 0
    # The dilation behaviour has nothing to run for a push.
    dilation = _ready(ClusterDilationBehaviour(trace_cfg.tree, trace_cfg.robot), handles)
    dilation.tick_once()
    assert dilation.status is Status.FAILURE


def test_interrupting_a_running_primitive_cancels_its_motion(
    board, handles, fake, trace_cfg, shallow_scene
):
    _push_choice(board, handles, trace_cfg, shallow_scene)
    push = _ready(DivergencePushBehaviour(trace_cfg.tree, trace_cfg.robot), handles)
    push.tick_once()
    fake.step(0.1)
    assert fake.motion_status().running
    push.stop(Status.INVALID)
    status = fake.motion_status()
    assert not status.running and status.outcome.message == "cancelled on request"


def test_nothing_to_do_ends_the_episode_with_what_is_left(board, trace_cfg, shallow_scene):
    _perceived(board, shallow_scene, trace_cfg)
    last = NothingToDo()
    last.tick_once()
    assert last.status is Status.SUCCESS
    end = board.get(keys.END)
    assert end.reason is EndReason.NO_ACTION and "not in a resolved pair" in end.message
