"""An episode run and written down: the tree of a config on a backend, each step handed to the
run folder's writer as it ends, the folder finished at the end. The simulated cell and the real
one differ only in the backend, the projection, the scorer and the scene's description."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from app.backends.gated_backend import GatedBackend
from app.output.episode_files import EpisodeWriter
from app.perception.draw_pool import DrawPool
from app.robot.kinematics import YumiKinematics
from app.tree.episode import EpisodeResult, EpisodeRunner, Scorer, StepRecord
from app.tree.root import create_root
from app.tree.tree_config import TraceConfig
from skills.projection import TableProjection


def run_recorded_episode(
    config: TraceConfig,
    backend: GatedBackend,
    kin: YumiKinematics,
    projection: TableProjection,
    *,
    run_dir: Path | None,
    scene: dict[str, Any],
    title: str,
    scorer: Scorer | None = None,
    on_step: Callable[[StepRecord], None] | None = None,
    display: Callable[[str], None] | None = None,
    draws: DrawPool | None = None,
) -> tuple[EpisodeResult, dict[str, Any] | None]:
    """Run ``config``'s tree on ``backend`` (closed afterwards, whatever happens); with
    ``run_dir``, write the run folder. Returns the episode and its final metrics (None
    without a run folder). Each step's redraws are traced by ``draws``, one pool kept for the
    episode (:mod:`app.perception.draw_pool`; the caller's, or else
    one of its own for the step perception's redraws, closed at the end)."""
    writer = (
        EpisodeWriter(run_dir, projection=projection, workspace=config.robot.workspace)
        if run_dir is not None
        else None
    )

    def step_done(record: StepRecord) -> None:
        if writer is not None:
            writer.write_step(record)
        if on_step is not None:
            on_step(record)

    root = create_root(config)
    own_pool = draws is None
    pool = DrawPool.for_redraws(config.step_perception.redraws) if draws is None else draws
    try:
        runner = EpisodeRunner(
            root,
            backend,
            kin,
            projection,
            config.robot,
            config.tree.tick_period_s,
            scorer=scorer,
            on_step=step_done,
            display=display,
            draws=pool,
        )
        result = runner.run()
    finally:
        if own_pool:
            pool.close()
        backend.close()
    metrics = writer.finish(result, scene, title, root) if writer is not None else None
    return result, metrics
