"""The behaviour tree's settings (``robot_config/tree.yaml``), typed and validated at load."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from app.config import CONFIG_DIR, PerceptionConfig, load_perception_config
from app.config_schema import bounded, build_section, read_yaml
from app.errors import ConfigError
from app.robot.robot_config import RobotConfig, load_robot_config

DEFAULT_TREE_CONFIG = CONFIG_DIR / "tree.yaml"


class TreeConfigError(ConfigError):
    """The tree's config file is missing or wrong."""


@dataclass(frozen=True)
class TreeConfig:
    max_steps: int = bounded(1, 100, "T_max: an episode ends after this many steps at the latest")
    explained_max_untraced_share: float = bounded(
        0.0,
        1.0,
        "an episode also ends when at most this share of the picture's cable lies on no trace "
        "and no object hides a cable (0: only when every pair is resolved)",
    )
    explained_from_step: int = bounded(
        0,
        100,
        "the explained-picture end applies from this step on (0: from the first picture; 1: "
        "only once the tree has acted at least once)",
    )
    redraws: int = bounded(
        0,
        16,
        "each step's picture is traced with this many noisy copies too, the draw that explains "
        "most of it kept (perception's redraws; in the closed loop this replaces its copies)",
    )
    same_place_widths: float = bounded(
        0.5, 50.0, "two primitives closer than this many cable widths are at the same place"
    )
    attempts_per_place: int = bounded(
        1, 10, "a primitive runs at most this often at the same place"
    )
    unblock_radius_widths: float = bounded(
        0.5, 20.0, "a point unblocks the unresolved traces passing this close to it"
    )
    objects_per_declutter: int = bounded(1, 2, "objects one declutter takes, one per arm")
    drop_clearance_widths: float = bounded(
        0.0, 50.0, "a dropped object stays this far from cables, hubs and other objects"
    )
    drop_grid_m: float = bounded(0.005, 0.2, "spacing of the grid drop points are searched on")
    drop_margin_m: float = bounded(0.0, 0.2, "drop points stay this far inside the workspace")
    tick_period_s: float = bounded(
        0.001, 1.0, "the backend's clock advances this much between ticks while a motion runs"
    )
    step_timeout_s: float = bounded(
        1.0, 3600.0, "a step whose motions run longer than this ends the episode"
    )


def load_tree_config(path: str | Path | None = None) -> TreeConfig:
    """The tree config at ``path`` (default: the shipped ``robot_config/tree.yaml``)."""
    p = Path(path) if path is not None else DEFAULT_TREE_CONFIG
    data = read_yaml(p, TreeConfigError, "tree config")
    return build_section(TreeConfig, data, str(p), TreeConfigError)


@dataclass(frozen=True)
class TraceConfig:
    """Everything the tree is built from: perception, the robot cell, the tree itself, and the
    perception method (``"trace"``, or ``"one-way"`` for the ablation's baseline)."""

    perception: PerceptionConfig
    robot: RobotConfig
    tree: TreeConfig
    method: str = "trace"

    @property
    def step_perception(self) -> PerceptionConfig:
        """The perception config each step's picture is traced with: the tree's ``redraws``
        in place of perception's own copies (for either method, so that the ablation's
        baseline sees the same pictures)."""
        redraws = replace(self.perception.redraws, copies=self.tree.redraws)
        return replace(self.perception, redraws=redraws)


def load_trace_config(
    perception: str | Path | None = None,
    robot: str | Path | None = None,
    tree: str | Path | None = None,
) -> TraceConfig:
    """The three config files (the shipped ones where a path is None), validated."""
    return TraceConfig(
        load_perception_config(perception), load_robot_config(robot), load_tree_config(tree)
    )
