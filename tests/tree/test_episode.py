"""Whole episodes of the tree on a fake backend: it ends when the cables are resolved, acts
where the picture is ambiguous, never repeats a primitive that changed nothing, records what
it could not do, recovers from a failed motion and ends cleanly on a backend fault."""

from __future__ import annotations

import cv2
import numpy as np

from app.backends.backend import BackendError
from app.backends.fake_backend import FakeBackend
from app.robot.kinematics import ARMS
from app.tree.episode_state import EndReason, Primitive
from tests.tree.conftest import run_episode, with_tree


def test_a_resolved_scene_ends_at_the_first_step_without_any_motion(trace_cfg, fake, kin):
    episode = run_episode(trace_cfg, fake, kin)
    assert episode.end.reason is EndReason.RESOLVED
    assert len(episode.steps) == 1 and episode.steps[0].action is None
    assert fake.motions == [] and fake.gripper_commands == []


def test_an_ambiguous_scene_gets_a_push_at_its_divergence_point(
    trace_cfg, fake, kin, shallow_scene
):
    fake.show(shallow_scene)
    episode = run_episode(trace_cfg, fake, kin)
    first = episode.steps[0]
    assert first.result.divergence_points
    action = first.action
    assert action is not None and action.primitive is Primitive.PUSH and action.outcome.ok
    points = np.array([d.xy for d in first.result.divergence_points])
    assert np.min(np.linalg.norm(points - np.array(action.target_xy), axis=1)) < 1e-6
    assert fake.motions, "the push moved the arm"
    assert all(m.arm == action.arm for m in fake.motions[: len(fake.motions)])


def test_an_explained_scene_ends_after_one_push_though_its_pairs_are_unresolved(
    explained_cfg, fake, kin, shallow_scene
):
    """With the shipped end, a picture whose cable all lies on traces ends the episode once
    the tree has acted once (one push here), pairs resolved or not; with the explained end
    from the first picture (``explained_from_step: 0``) before any motion."""
    fake.show(shallow_scene)
    episode = run_episode(explained_cfg, fake, kin)
    assert episode.end.reason is EndReason.EXPLAINED
    first = episode.steps[0]
    assert first.result.divergence_points
    assert len(first.result.paired_connectors) < len(first.result.connectors)
    assert len(episode.steps) == 2 and first.action.primitive is Primitive.PUSH
    assert episode.steps[1].action is None and fake.motions

    still = FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS}, image=shallow_scene)
    episode = run_episode(with_tree(explained_cfg, explained_from_step=0), still, kin)
    assert episode.end.reason is EndReason.EXPLAINED
    assert len(episode.steps) == 1 and episode.steps[0].action is None
    assert still.motions == [] and still.gripper_commands == []


def test_an_object_no_arm_can_take_ends_the_step_explained_without_a_push(
    explained_cfg, fake, kin, shallow_scene
):
    """An explained picture but for an object wider than the open gripper on a cable: the
    declutter refuses it, and the same step ends explained (the object cannot be taken off)
    instead of going on to push the cables."""
    image = shallow_scene.copy()
    cv2.rectangle(image, (430, 220), (560, 330), (200, 150, 140), -1)  # wider than the open gripper
    fake.show(image)
    episode = run_episode(with_tree(explained_cfg, explained_from_step=0), fake, kin)
    assert episode.end.reason is EndReason.EXPLAINED, episode.end.message
    assert "cannot be taken off" in episode.end.message
    (only,) = episode.steps
    assert any(o.occludes or o.hides_cable for o in only.result.objects)
    assert only.action is not None and only.action.primitive is None and only.action.refusals
    assert fake.motions == [] and fake.gripper_commands == []


def test_a_primitive_that_changed_nothing_is_never_repeated_there(
    trace_cfg, fake, kin, shallow_scene
):
    # The fake's scene never changes: every push changes nothing.
    fake.show(shallow_scene)
    config = with_tree(trace_cfg, max_steps=10)
    episode = run_episode(config, fake, kin)
    assert episode.end.reason is EndReason.NO_ACTION
    pushes = [s.action for s in episode.steps if s.action and s.action.primitive]
    assert pushes
    radius = config.tree.same_place_widths * episode.steps[0].result.cable_width_px
    xy = np.array([a.target_xy for a in pushes])
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=2) + np.eye(len(xy)) * 1e9
    assert gaps.min() > radius
    last = episode.steps[-1].action
    assert last is not None and last.primitive is None
    assert any("changed nothing" in r.why_not for r in last.refusals)


def test_t_max_ends_the_episode(trace_cfg, fake, kin, shallow_scene, steep_scene):
    # The scene alternates, so every primitive "changes" something, and T_max must end it.
    fake.show(shallow_scene)
    scenes = [shallow_scene, shallow_scene[:, ::-1].copy()]

    def alternate(record):
        fake.show(scenes[(record.index + 1) % 2])

    config = with_tree(trace_cfg, max_steps=2, attempts_per_place=10)
    episode = run_episode(config, fake, kin, on_step=alternate)
    assert episode.end.reason is EndReason.T_MAX
    assert len(episode.steps) == 3  # observations at t = 0, 1, 2
    assert sum(episode.primitives().values()) == 2


class _FarProjection:
    """A camera whose pixels all lie 2 m in front of the robot: out of either arm's reach."""

    def pixel_to_table(self, xy):
        return 2.0 + 0.0005 * float(xy[1]), 0.0005 * float(xy[0])

    def table_to_pixel(self, x, y):
        return y / 0.0005, (x - 2.0) / 0.0005


def test_unreachable_points_are_refused_with_reasons_and_nothing_moves(
    trace_cfg, fake, kin, shallow_scene
):
    fake.show(shallow_scene)
    episode = run_episode(trace_cfg, fake, kin, projection=_FarProjection())
    assert episode.end.reason is EndReason.NO_ACTION
    assert fake.motions == []
    refusals = episode.steps[0].action.refusals
    planned = [r for r in refusals if not r.why_not.startswith("no plan in the image")]
    assert planned and all("precondition failure" in r.why_not for r in planned)
    assert all("m on the table, outside the workspace" in r.why_not for r in planned)


def test_a_failed_motion_is_recorded_and_the_arm_goes_home(trace_cfg, fake, kin, shallow_scene):
    fake.show(shallow_scene)
    fake.fail_next_motion("blocked by a cable")
    config = with_tree(trace_cfg, max_steps=1)
    episode = run_episode(config, fake, kin)
    action = episode.steps[0].action
    assert action.primitive is Primitive.PUSH and not action.outcome.ok
    assert "blocked by a cable" in action.outcome.message
    # The recovery went home: the arm ends at its nominal posture.
    q = fake.joint_state()[action.arm]
    np.testing.assert_allclose(q, kin.nominal(action.arm), atol=1e-3)
    assert episode.end.reason is EndReason.T_MAX


class _CameraDies(FakeBackend):
    """A fake whose camera fails after ``n`` captures."""

    def __init__(self, *args, n: int, **kw):
        super().__init__(*args, **kw)
        self.left = n

    def capture_image(self):
        if self.left == 0:
            raise BackendError("camera: no frame")
        self.left -= 1
        return super().capture_image()


def test_a_backend_fault_ends_the_episode_cleanly_with_the_arms_home(trace_cfg, kin, shallow_scene):
    from app.robot.kinematics import ARMS

    fake = _CameraDies({a: kin.arm_joints(a) for a in ARMS}, image=shallow_scene, n=1)
    episode = run_episode(trace_cfg, fake, kin)
    assert episode.end.reason is EndReason.FAULT
    assert "no frame" in episode.end.message
    assert len(episode.steps) == 1 and episode.steps[0].action.primitive is Primitive.PUSH
    for arm in ARMS:
        np.testing.assert_allclose(fake.joint_state()[arm], kin.nominal(arm), atol=1e-3)


def test_the_same_scene_and_config_give_the_same_episode(trace_cfg, kin, shallow_scene):
    from app.robot.kinematics import ARMS

    runs = []
    for _ in range(2):
        fake = FakeBackend({a: kin.arm_joints(a) for a in ARMS}, image=shallow_scene)
        episode = run_episode(trace_cfg, fake, kin)
        runs.append([(s.action.primitive, s.action.target_xy) for s in episode.steps if s.action])
    assert runs[0] == runs[1]


def test_an_object_on_a_cable_is_taken_off_first_and_put_down_elsewhere(
    trace_cfg, fake, kin, steep_scene
):
    import cv2

    image = steep_scene.copy()
    # A soft-coloured 40 px box (20 mm through the fake camera) on the cables' crossing region.
    cv2.rectangle(image, (460, 250), (500, 290), (200, 150, 140), -1)
    fake.show(image)
    episode = run_episode(with_tree(trace_cfg, max_steps=3), fake, kin)
    first = episode.steps[0]
    hiding = [o for o in first.result.objects if o.occludes]
    assert hiding, "the box hides the cables"
    action = first.action
    assert action.primitive is Primitive.DECLUTTER and action.outcome.ok
    assert np.hypot(action.target_xy[0] - 480, action.target_xy[1] - 270) < 10
    arm = action.arm
    assert fake.gripper_commands[:3] == [(arm, 0.025), (arm, 0.0), (arm, 0.025)]
    # The fake's scene does not change, so the declutter changed nothing: never again there.
    primitives = [s.action.primitive for s in episode.steps if s.action]
    assert primitives.count(Primitive.DECLUTTER) == 1


def test_the_one_way_baseline_runs_the_same_tree_with_one_trace_per_cable(
    trace_cfg, fake, kin, steep_scene
):
    import dataclasses

    episode = run_episode(dataclasses.replace(trace_cfg, method="one-way"), fake, kin)
    first = episode.steps[0].result
    assert len(first.traces) == 2 and len(first.connectors) == 4
    assert episode.end.reason is EndReason.RESOLVED


def test_two_objects_far_apart_come_off_in_one_step_by_both_arms(trace_cfg, fake, kin, steep_scene):
    import cv2

    from tests.skills.conftest import AffineProjection

    image = steep_scene.copy()
    cv2.rectangle(image, (380, 130), (420, 170), (200, 150, 140), -1)
    cv2.rectangle(image, (700, 215), (740, 255), (140, 170, 200), -1)
    fake.show(image)
    # the image over the table's middle, so that each box has its own arm
    projection = AffineProjection(0.0007, (0.55, 560 * 0.0007))
    episode = run_episode(with_tree(trace_cfg, max_steps=2), fake, kin, projection)
    first = episode.steps[0].action
    assert first.primitive is Primitive.DECLUTTER and first.outcome.ok and first.arm == "both"
    assert episode.primitives()["declutter"] >= 1 and episode.both_arms_steps() >= 1
    assert fake.bimanual_motions


def test_each_step_is_traced_with_the_tree_s_redraws_for_either_method(trace_cfg, kin, steep_scene):
    """The tree's ``redraws`` replace perception's own copies in the closed loop: every step's
    result says how many draws it chose from, and the one-way baseline sees as many."""
    import dataclasses

    assert trace_cfg.perception.redraws.copies == 0  # perception alone traces once
    assert trace_cfg.tree.redraws == 4 and trace_cfg.step_perception.redraws.copies == 4
    assert dataclasses.replace(trace_cfg.step_perception, redraws=trace_cfg.perception.redraws) == (
        trace_cfg.perception
    )  # nothing else changes
    for method, draws in (("trace", 3), ("one-way", 3), ("trace", 1)):
        config = with_tree(dataclasses.replace(trace_cfg, method=method), redraws=draws - 1)
        backend = FakeBackend({arm: kin.arm_joints(arm) for arm in ARMS}, image=steep_scene)
        episode = run_episode(config, backend, kin)
        shares = [len(s.result.draw_untraced_shares) for s in episode.steps]
        assert shares == [draws if draws > 1 else 0] * len(episode.steps), (method, draws)
