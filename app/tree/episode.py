"""Running an episode: the tree ticked step after step on a backend until it says it is done.

:func:`run_episode` works on any backend (the pybullet cell, the real robot, a test fake). It
ticks the tree; while a primitive runs it advances the backend's clock by ``tick_period_s``
between ticks (simulated time in the cell; a wait on the robot). Each pass of the tree is one
step: when a pass ends, the step is recorded (:class:`StepRecord`) and handed to
``on_step``. The episode ends when the tree writes ``/episode/end``; then both arms are sent
home (a lift first when one stopped low), which a faulted backend may refuse (logged).

``scorer``, when given, scores each step's perception result against the truth at the moment
the image was taken (the simulated cell knows it; the real robot does not). It is called in the
same tick as the observation, before the backend's clock moves again, and never feeds the tree.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import py_trees
from py_trees.common import Status

from app.backends.gated_backend import GatedBackend
from app.errors import TraceError
from app.evaluation.metric import SceneScore
from app.perception.draw_pool import IN_PROCESS, DrawPool
from app.perception.pipeline import PerceptionResult
from app.robot.kinematics import ARMS, YumiKinematics
from app.robot.robot_config import RobotConfig
from app.tree import keys
from app.tree.episode_state import EndReason, EpisodeEnd, Primitive, StepAction
from skills.move_home import MoveHome
from skills.projection import TableProjection
from skills.sequence import BOTH_ARMS, execute_plan

log = logging.getLogger(__name__)

#: Scores a step's perception result against the truth of that moment (None: not known).
Scorer = Callable[[PerceptionResult], SceneScore | None]


@dataclass
class StepRecord:
    """One step: its image, what perception made of it, its score (when the truth is known),
    what the tree did, the tree's state at the end of the step, and how long it took."""

    index: int
    image: np.ndarray
    result: PerceptionResult
    score: SceneScore | None
    action: StepAction | None
    tree_text: str
    wall_s: float

    @property
    def percent(self) -> float | None:
        return None if self.score is None else self.score.percent_correct


@dataclass
class EpisodeResult:
    """Every step of an episode and how it ended."""

    steps: list[StepRecord] = field(default_factory=list)
    end: EpisodeEnd = field(default_factory=lambda: EpisodeEnd(EndReason.FAULT, "not run"))
    wall_s: float = 0.0
    sim_s: float = 0.0

    @property
    def initial_percent(self) -> float | None:
        return self.steps[0].percent if self.steps else None

    @property
    def final_percent(self) -> float | None:
        return self.steps[-1].percent if self.steps else None

    @property
    def all_correct(self) -> bool | None:
        if not self.steps or self.steps[-1].score is None:
            return None
        score = self.steps[-1].score
        return score.cables_fully_correct == len(score.cables)

    def primitives(self) -> dict[str, int]:
        """Primitives run, by type (a declutter of two objects counts once, as in the paper)."""
        counts = {p.value: 0 for p in Primitive}
        for step in self.steps:
            if step.action is not None and step.action.primitive is not None:
                counts[step.action.primitive.value] += 1
        return counts

    def both_arms_steps(self) -> int:
        """Steps whose primitive moved both arms at once (a declutter of two objects)."""
        return sum(
            1 for step in self.steps if step.action is not None and step.action.arm == BOTH_ARMS
        )


_MARK = {
    Status.SUCCESS: "✓",
    Status.FAILURE: "✕",
    Status.RUNNING: "*",
    Status.INVALID: "-",
}


class PassRecorder(py_trees.visitors.VisitorBase):
    """The status and feedback message of every behaviour visited during one pass of the tree
    (all its ticks), kept after py_trees resets finished behaviours; :meth:`text` draws the
    tree with them."""

    def __init__(self) -> None:
        super().__init__(full=False)
        self.seen: dict = {}

    def start_pass(self) -> None:
        self.seen = {}

    def run(self, behaviour: py_trees.behaviour.Behaviour) -> None:
        self.seen[behaviour.id] = (behaviour.status, behaviour.feedback_message)

    def text(self, root: py_trees.behaviour.Behaviour) -> str:
        lines: list[str] = []

        def walk(b: py_trees.behaviour.Behaviour, depth: int) -> None:
            status, message = self.seen.get(b.id, (Status.INVALID, ""))
            line = f"{'    ' * depth}{b.name} [{_MARK[status]}]"
            lines.append(line + (f" -- {message}" if message else ""))
            for child in b.children:
                walk(child, depth + 1)

        walk(root, 0)
        return "\n".join(lines)


class EpisodeRunner:
    """Ticks ``root`` on ``backend`` until the episode ends (see the module docstring)."""

    def __init__(
        self,
        root: py_trees.behaviour.Behaviour,
        backend: GatedBackend,
        kinematics: YumiKinematics,
        projection: TableProjection,
        robot_cfg: RobotConfig,
        tick_period_s: float,
        scorer: Scorer | None = None,
        on_step: Callable[[StepRecord], None] | None = None,
        display: Callable[[str], None] | None = None,
        draws: DrawPool = IN_PROCESS,
    ) -> None:
        self.tree = py_trees.trees.BehaviourTree(root)
        self.recorder = PassRecorder()
        self.tree.visitors.append(self.recorder)
        self.backend = backend
        self.kin = kinematics
        self.projection = projection
        self.robot_cfg = robot_cfg
        self.tick_period_s = tick_period_s
        self.scorer = scorer
        self.on_step = on_step
        self.display = display
        self.draws = draws
        self.bb = py_trees.blackboard.Client(name="episode runner")
        for key in keys.ALL:
            self.bb.register_key(key=key, access=py_trees.common.Access.WRITE)

    def run(self) -> EpisodeResult:
        """The whole episode; the blackboard is cleared first."""
        py_trees.blackboard.Blackboard.clear()
        self.tree.setup(
            backend=self.backend,
            kinematics=self.kin,
            projection=self.projection,
            draws=self.draws,
        )
        episode = EpisodeResult()
        t_wall0, t_sim0 = time.perf_counter(), self.backend.now_s()
        step_started = time.perf_counter()
        observed = recorded = -1
        score: SceneScore | None = None
        shown = ""
        while True:
            self.tree.tick()
            step = self.bb.get(keys.STEP) if self.bb.exists(keys.STEP) else -1
            if step != observed and self.bb.exists(keys.PERCEPTION):
                observed = step
                score = self.scorer(self.bb.get(keys.PERCEPTION)) if self.scorer else None
            if self.display is not None:
                text = self.recorder.text(self.tree.root)
                if text != shown:
                    self.display(text)
                    shown = text
            status = self.tree.root.status
            end = self.bb.get(keys.END) if self.bb.exists(keys.END) else None
            if status is Status.RUNNING and end is None:
                self.backend.step(self.tick_period_s)
                continue
            if step > recorded and self.bb.exists(keys.PERCEPTION) and observed == step:
                recorded = step
                record = StepRecord(
                    index=step,
                    image=self.bb.get(keys.IMAGE),
                    result=self.bb.get(keys.PERCEPTION),
                    score=score,
                    action=self.bb.get(keys.ACTION),
                    tree_text=self.recorder.text(self.tree.root),
                    wall_s=time.perf_counter() - step_started,
                )
                episode.steps.append(record)
                if self.on_step is not None:
                    self.on_step(record)
            step_started = time.perf_counter()
            self.recorder.start_pass()
            if end is not None:
                episode.end = end
                break
            if status is Status.FAILURE:
                # Every option failed without ending the episode: a defect in the tree.
                episode.end = EpisodeEnd(EndReason.FAULT, "the tree failed without a reason")
                break
        self.tree.interrupt()
        self._send_home()
        episode.wall_s = time.perf_counter() - t_wall0
        episode.sim_s = self.backend.now_s() - t_sim0
        log.info("episode ended (%s): %s", episode.end.reason.value, episode.end.message)
        return episode

    def _send_home(self) -> None:
        """Both arms home, a lift first when one is low; refused or failing moves are logged."""
        home = MoveHome(self.kin, self.robot_cfg)
        for arm in ARMS:
            try:
                self.backend.sync_kinematics()
                q = self.kin.arm_joints(arm)
                if np.allclose(q, self.kin.nominal(arm), atol=1e-3):
                    continue
                plan = home.plan_recovery(arm)
                if not plan.ok:
                    log.warning("cannot send the %s arm home: %s", arm, plan.outcome.message)
                    continue
                outcome = execute_plan(self.backend, plan)
                if not outcome.ok:
                    log.warning("the %s arm did not get home: %s", arm, outcome.message)
            except TraceError as exc:
                log.warning("cannot send the %s arm home: %s", arm, exc)
