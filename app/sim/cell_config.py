"""Typed, validated simulated-cell configuration, loaded from ``robot_config/cell.yaml``.

The file describes the pybullet world: the table and the cable workspace on it, the hubs and
their plugs, the cables (size, links, mass, friction, damping, bending stiffness), the
foreground objects, the background clutter, the physics settings and the render's lighting.
Every key is required; unknown, missing, mistyped and out-of-range keys are refused with a
one-line :class:`CellConfigError` naming the file and the key (the project's one loader,
:mod:`app.config_schema`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from app.config_schema import build_section, read_yaml
from app.errors import ConfigError

CONFIG_DIR = Path(__file__).resolve().parent.parent.parent / "robot_config"
DEFAULT_CELL_CONFIG = CONFIG_DIR / "cell.yaml"

RGB = tuple[float, float, float]


class CellConfigError(ConfigError):
    """The cell configuration file is missing, malformed, or holds an invalid value."""


def bounds(lo: float, hi: float) -> dict[str, tuple[float, float]]:
    """Field metadata: the value (or every number in it) lies in the closed range [lo, hi]."""
    return {"range": (lo, hi)}


@dataclass(frozen=True)
class TableConfig:
    """The table box; its top is the plane the cables lie on."""

    surface_z_m: float = field(metadata=bounds(-1.0, 2.0))
    centre_x_m: float = field(metadata=bounds(-2.0, 2.0))
    centre_y_m: float = field(metadata=bounds(-2.0, 2.0))
    size_x_m: float = field(metadata=bounds(0.05, 5.0))
    size_y_m: float = field(metadata=bounds(0.05, 5.0))
    thickness_m: float = field(metadata=bounds(0.005, 0.5))
    colour_rgb: RGB = field(metadata=bounds(0.0, 1.0))
    lateral_friction: float = field(metadata=bounds(0.0, 5.0))


@dataclass(frozen=True)
class WorkspaceConfig:
    """The cable workspace rectangle on the table, world frame."""

    x_min_m: float = field(metadata=bounds(-2.0, 2.0))
    x_max_m: float = field(metadata=bounds(-2.0, 2.0))
    y_min_m: float = field(metadata=bounds(-2.0, 2.0))
    y_max_m: float = field(metadata=bounds(-2.0, 2.0))

    @property
    def centre_xy(self) -> tuple[float, float]:
        """The workspace centre on the table."""
        return 0.5 * (self.x_min_m + self.x_max_m), 0.5 * (self.y_min_m + self.y_max_m)


@dataclass(frozen=True)
class HubConfig:
    """Hubs (black boxes fixed to the table) and the plug at each connector."""

    along_m: float = field(metadata=bounds(0.01, 0.3))
    across_m: float = field(metadata=bounds(0.01, 0.3))
    height_m: float = field(metadata=bounds(0.005, 0.3))
    colour_rgb: RGB = field(metadata=bounds(0.0, 1.0))
    four_hubs_from_cables: int = field(metadata=bounds(2, 20))
    plug_length_m: float = field(metadata=bounds(0.001, 0.1))
    plug_width_m: float = field(metadata=bounds(0.001, 0.05))
    plug_height_m: float = field(metadata=bounds(0.001, 0.05))
    plug_colour_rgb: RGB = field(metadata=bounds(0.0, 1.0))


@dataclass(frozen=True)
class CableConfig:
    """One cable: a chain of capsules joined point to point, with a soft bending stiffness."""

    length_m: float = field(metadata=bounds(0.2, 5.0))
    diameter_m: float = field(metadata=bounds(0.001, 0.02))
    link_length_m: float = field(metadata=bounds(0.002, 0.05))
    mass_per_m_kg: float = field(metadata=bounds(0.001, 1.0))
    lateral_friction: float = field(metadata=bounds(0.0, 5.0))
    rolling_friction: float = field(metadata=bounds(0.0, 0.1))
    spinning_friction: float = field(metadata=bounds(0.0, 0.1))
    linear_damping: float = field(metadata=bounds(0.0, 1.0))
    angular_damping: float = field(metadata=bounds(0.0, 1.0))
    bend_max_force_n: float = field(metadata=bounds(0.0, 10.0))
    lay_gap_m: float = field(metadata=bounds(0.0, 0.005))
    colour_rgb: RGB = field(metadata=bounds(0.0, 1.0))

    @property
    def radius_m(self) -> float:
        """Half the diameter."""
        return 0.5 * self.diameter_m


@dataclass(frozen=True)
class ObjectConfig:
    """Foreground objects (boxes and cylinders) dropped on the cables."""

    count_min: int = field(metadata=bounds(0, 10))
    count_max: int = field(metadata=bounds(0, 10))
    size_min_m: float = field(metadata=bounds(0.005, 0.3))
    size_max_m: float = field(metadata=bounds(0.005, 0.3))
    height_min_m: float = field(metadata=bounds(0.005, 0.3))
    height_max_m: float = field(metadata=bounds(0.005, 0.3))
    mass_kg: float = field(metadata=bounds(0.001, 5.0))
    lateral_friction: float = field(metadata=bounds(0.0, 5.0))
    rolling_friction: float = field(metadata=bounds(0.0, 0.1))
    spinning_friction: float = field(metadata=bounds(0.0, 0.1))
    cylinder_share: float = field(metadata=bounds(0.0, 1.0))
    drop_height_m: float = field(metadata=bounds(0.0, 0.1))
    clearance_m: float = field(metadata=bounds(0.0, 0.5))
    colours_rgb: tuple[RGB, ...] = field(metadata=bounds(0.0, 1.0))


@dataclass(frozen=True)
class BackgroundConfig:
    """Background clutter: a texture on the table and distractors lying on it, clear of the
    cables: white cable ties, pale labels and dark screws."""

    texture_strength: float = field(metadata=bounds(0.0, 100.0))
    blotch_size_m: float = field(metadata=bounds(0.001, 0.5))
    distractor_count_min: int = field(metadata=bounds(0, 20))
    distractor_count_max: int = field(metadata=bounds(0, 20))
    distractor_clearance_m: float = field(metadata=bounds(0.0, 0.2))
    """From every cable's centreline (and twice that from the hubs and each other)."""
    tie_length_m: tuple[float, float] = field(metadata=bounds(0.005, 0.3))
    tie_width_m: float = field(metadata=bounds(0.001, 0.02))
    tie_colour_rgb: RGB = field(metadata=bounds(0.0, 1.0))
    label_size_m: tuple[float, float] = field(metadata=bounds(0.005, 0.1))
    label_colour_rgb: RGB = field(metadata=bounds(0.0, 1.0))
    screw_diameter_m: float = field(metadata=bounds(0.001, 0.02))
    screw_colour_rgb: RGB = field(metadata=bounds(0.0, 1.0))


@dataclass(frozen=True)
class SimulationConfig:
    """Physics settings."""

    timestep_s: float = field(metadata=bounds(0.0005, 0.02))
    solver_iterations: int = field(metadata=bounds(1, 500))
    cone_friction: bool
    """Friction as a cone (pybullet's default) or, cheaper, as a pyramid of two directions."""
    contact_breaking_threshold_m: float = field(metadata=bounds(0.0005, 0.05))
    """How far apart two shapes may be and still get contact points (it also pads every
    body's bounding box for the broadphase)."""
    gravity_m_s2: float = field(metadata=bounds(0.0, 20.0))
    settle_time_s: float = field(metadata=bounds(0.0, 10.0))
    free_space_clearance_m: float = field(metadata=bounds(0.0, 0.5))
    """While the cables and objects are at rest and every moving robot link's box is farther
    than this from every other body's, the pybullet backend lets time pass without physics (0:
    always simulate)."""
    rest_window_s: float = field(metadata=bounds(0.001, 2.0))
    rest_motion_m: float = field(metadata=bounds(0.0, 0.01))
    """The cables and objects are at rest when none moved this far over ``rest_window_s``."""


@dataclass(frozen=True)
class RenderConfig:
    """Lighting and sensor noise of the rendered image."""

    light_direction: tuple[float, float, float] = field(metadata=bounds(-10.0, 10.0))
    ambient: float = field(metadata=bounds(0.0, 1.0))
    diffuse: float = field(metadata=bounds(0.0, 1.0))
    specular: float = field(metadata=bounds(0.0, 1.0))
    cable_rim_brightness: float = field(metadata=bounds(0.0, 1.0))
    cable_top_brightness: float = field(metadata=bounds(0.0, 1.0))
    noise_sigma: float = field(metadata=bounds(0.0, 20.0))


@dataclass(frozen=True)
class RobotConfig:
    """The optional YuMi in the world, parked out of the camera's view."""

    urdf_file: str
    """Relative to the cell file."""
    park_right_rad: tuple[float, float, float, float, float, float, float] = field(
        metadata=bounds(-6.3, 6.3)
    )
    """Parked joints of the right arm, controller numbering (joint_1 .. joint_7)."""
    park_left_rad: tuple[float, float, float, float, float, float, float] = field(
        metadata=bounds(-6.3, 6.3)
    )


@dataclass(frozen=True)
class CellConfig:
    """The whole simulated cell."""

    table: TableConfig
    workspace: WorkspaceConfig
    hubs: HubConfig
    cable: CableConfig
    objects: ObjectConfig
    background: BackgroundConfig
    simulation: SimulationConfig
    render: RenderConfig
    robot: RobotConfig
    source_dir: Path = field(default=CONFIG_DIR, compare=False)
    """Folder of the file the config came from (relative paths in it start there)."""


def _check(cfg: CellConfig, source: str) -> None:
    """Checks between values: boxes with min < max, a workspace on the table, min <= max."""
    ws, tb, ob = cfg.workspace, cfg.table, cfg.objects
    if ws.x_min_m >= ws.x_max_m or ws.y_min_m >= ws.y_max_m:
        raise CellConfigError(f"{source}: 'workspace' needs x_min_m < x_max_m, y_min_m < y_max_m")
    if (
        ws.x_min_m < tb.centre_x_m - tb.size_x_m / 2
        or ws.x_max_m > tb.centre_x_m + tb.size_x_m / 2
        or ws.y_min_m < tb.centre_y_m - tb.size_y_m / 2
        or ws.y_max_m > tb.centre_y_m + tb.size_y_m / 2
    ):
        raise CellConfigError(f"{source}: 'workspace' must lie on the table")
    for lo, hi in (("count_min", "count_max"), ("size_min_m", "size_max_m")):
        if getattr(ob, lo) > getattr(ob, hi):
            raise CellConfigError(f"{source}: 'objects.{lo}' must be <= 'objects.{hi}'")
    if ob.height_min_m > ob.height_max_m:
        raise CellConfigError(f"{source}: 'objects.height_min_m' must be <= 'height_max_m'")
    bg = cfg.background
    if bg.distractor_count_min > bg.distractor_count_max:
        raise CellConfigError(
            f"{source}: 'background.distractor_count_min' must be <= 'distractor_count_max'"
        )
    for key in ("tie_length_m", "label_size_m"):
        lo, hi = getattr(bg, key)
        if lo > hi:
            raise CellConfigError(f"{source}: 'background.{key}' must be [smallest, largest]")
    if cfg.cable.link_length_m < 2.0 * cfg.cable.diameter_m:
        raise CellConfigError(f"{source}: 'cable.link_length_m' must be >= 2 cable diameters")


def load_cell_config(path: str | Path | None = None) -> CellConfig:
    """Load and validate a cell file (default ``robot_config/cell.yaml``).

    Raises:
        CellConfigError: the file is missing, not YAML, or a key is missing, unknown,
            mistyped or out of range.
    """
    p = Path(path) if path is not None else DEFAULT_CELL_CONFIG
    cfg = build_section(
        CellConfig, read_yaml(p, CellConfigError, "cell config"), str(p), CellConfigError
    )
    _check(cfg, str(p))
    return dataclasses.replace(cfg, source_dir=p.resolve().parent)
