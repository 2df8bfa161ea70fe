"""Typed, validated configuration, loaded from YAML in ``robot_config/``.

Every algorithm threshold lives here, with its unit in its name. Pixel quantities are given in
cable widths (``*_widths``) and turned into pixels with the cable width measured from the image,
so nothing is tied to one image size. Loading checks every key (unknown keys are refused, a
typo must not silently fall back to a default), every type and every range.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from app.config_schema import bounded, build_section, read_yaml
from app.errors import ConfigError

REPO_ROOT = Path(__file__).resolve().parent.parent
CONFIG_DIR = REPO_ROOT / "robot_config"
DEFAULT_PERCEPTION_CONFIG = CONFIG_DIR / "perception.yaml"
SEGMENTERS = ("learned", "classical", "auto")


@dataclass(frozen=True)
class SegmentationConfig:
    """Cable segmentation from the image alone: classical (app/perception/segmentation.py) or
    learned (app/perception/learned_segmentation.py)."""

    segmenter: str = field(
        metadata={
            "doc": "learned (the ONNX network), classical (top-hat and local threshold) or "
            "auto (see README: The learned segmenter)"
        }
    )
    model_file: str = field(
        metadata={"doc": "the learned segmenter's ONNX file; relative paths start at the repo"}
    )
    learned_long_side_px: int = bounded(
        128, 4096, "the learned segmenter sees the image shrunk to at most this long side"
    )
    learned_threshold: float = bounded(
        0.05, 0.95, "a pixel is cable where the learned probability exceeds this"
    )
    learned_threads: int = bounded(1, 64, "CPU threads onnxruntime may use for the network")
    auto_max_foreign_share: float = bounded(
        0.0, 1.0, "auto: the classical mask unless more than this share of it lies off the learned"
    )
    grey_for_colour: bool = field(
        metadata={
            "doc": "give both segmenters a grey picture where the cables or the table are "
            "coloured (false: always the picture as it is)"
        }
    )
    min_colour_share: float = bounded(
        0.0, 1.0, "coloured cables: more than this share of their difference from the table"
    )
    min_table_colour_share: float = bounded(
        0.0,
        1.0,
        "a coloured table: more than this share of its typical colour is not grey (dark cables "
        "on one get the grey picture too)",
    )
    min_brightness_share: float = bounded(
        0.0,
        1.0,
        "coloured cables whose difference from the table is less than this share brightness: "
        "the grey picture adds their colour difference",
    )

    probe_long_side_px: int = bounded(
        256, 4096, "long side of the downscaled copy on which the cable width is first probed"
    )
    working_cable_width_px: float = bounded(
        3.0, 20.0, "images are processed at a scale where cables are about this wide"
    )
    background_kernel_widths: float = bounded(
        2.0, 20.0, "side of the background (top-hat) kernel, in cable widths"
    )
    denoise_sigma_widths: float = bounded(0.0, 2.0, "Gaussian pre-smoothing, in cable widths")
    min_contrast_noise_ratio: float = bounded(
        1.0, 50.0, "cable contrast must exceed this many times the noise level"
    )
    min_global_contrast_ratio: float = bounded(
        0.0, 1.0, "a cable's contrast is at least this share of the cables' typical contrast"
    )
    min_component_area_widths2: float = bounded(
        0.0, 1000.0, "mask components smaller than this many square widths are dropped"
    )
    min_component_elongation: float = bounded(
        1.0, 100.0, "a kept component must be at least this many widths long"
    )

    def __post_init__(self) -> None:
        if self.segmenter not in SEGMENTERS:
            raise ConfigError(
                f"segmentation.segmenter: must be one of {', '.join(SEGMENTERS)}, "
                f"got {self.segmenter!r}"
            )


@dataclass(frozen=True)
class HubConfig:
    """Hub (dark rectangle) and connector detection (app/perception/hubs.py, connectors.py)."""

    min_short_side_widths: float = bounded(1.0, 200.0, "hub's short side, in cable widths")
    max_area_fraction: float = bounded(0.001, 0.5, "hub area at most this image fraction")
    max_aspect_ratio: float = bounded(1.0, 20.0, "hub's long side over its short side")
    min_rectangularity: float = bounded(0.3, 1.0, "hub area over its bounding-box area")
    min_darkness_noise_ratio: float = bounded(
        0.5, 50.0, "hub must be darker than the table by this many noise levels"
    )
    contact_band_widths: float = bounded(
        0.1, 5.0, "a connector is cable within this distance of the hub's border"
    )
    plug_gap_widths: float = bounded(
        0.0, 20.0, "a cable ending this close to a hub, pointing at it, is plugged into it"
    )
    min_connector_score: float = bounded(
        0.0, 1.0, "share of the first three widths out from a connector that must be cable"
    )
    max_connector_extent_widths: float = bounded(
        1.0, 20.0, "a connector's extent along the hub border, at most"
    )
    min_connector_spacing_widths: float = bounded(
        0.5, 20.0, "two connectors on one hub are at least this far apart"
    )
    free_end_min_branch_widths: float = bounded(
        0.5, 50.0, "a free cable end (no hubs) is the tip of a branch at least this long"
    )


@dataclass(frozen=True)
class TracerConfig:
    """The single-cable tracer (app/perception/tracer.py)."""

    step_widths: float = bounded(0.2, 3.0, "step length, in cable widths")
    start_snap_widths: float = bounded(
        0.5, 10.0, "a start off the cable moves to the nearest cable pixel within this distance"
    )
    lookahead_widths: float = bounded(0.5, 10.0, "how far ahead each heading is tested")
    max_turn_deg: float = bounded(5.0, 90.0, "largest heading change in one step")
    n_headings: int = bounded(3, 91, "candidate headings tested per step")
    bend_weight: float = bounded(0.0, 100.0, "cost of a heading change, per rad^2")
    through_line_penalty: float = bounded(
        0.0, 5.0, "cost of a heading whose line runs back through here along another cable"
    )
    min_coverage: float = bounded(0.05, 1.0, "fraction of a ray on cable to continue")
    max_gap_widths: float = bounded(0.0, 30.0, "longest gap bridged along the heading")
    junction_width_ratio: float = bounded(
        1.1, 5.0, "a cross-section wider than this many widths is a crossing: no recentring"
    )
    lane_width_ratio: float = bounded(
        1.0, 5.0, "a cross-section up to this many widths is two cables side by side: keep lane"
    )
    recentre_gain: float = bounded(0.0, 1.0, "fraction of the offset corrected per step")
    curvature_memory: float = bounded(0.0, 0.99, "smoothing of the curvature estimate")
    arrive_radius_widths: float = bounded(
        0.5, 10.0, "a trace ends at a connector when it comes this close"
    )
    min_cable_widths: float = bounded(
        0.0, 1000.0, "a trace reaches no connector before it is this many widths long"
    )
    same_hub_pairs: bool = field(
        metadata={"doc": "may a cable link two connectors of one hub (false: hub to hub only)"}
    )
    own_hub_retries: int = bounded(
        0,
        5,
        "times a trace that ended at another plug of its own hub is traced again with that "
        "plug closed (0: never; unused with same_hub_pairs)",
    )
    own_hub_retry_widths: float = bounded(
        0.0,
        1000.0,
        "only a trace back at its own hub within this many widths of trace is traced again",
    )
    max_length_factor: float = bounded(
        1.0, 10.0, "a trace is at most this many times the total cable length in the mask"
    )
    max_revisits: int = bounded(1, 20, "times a trace may pass one place at one heading")
    junction_guide_weight: float = bounded(
        0.0,
        20.0,
        "where another cable comes near, weight of the learned junction guide's log-probability "
        "of each heading (0: the guide is off)",
    )
    junction_guide_smoothing: float = bounded(
        0.0,
        0.9,
        "share of the guide's answer at the step before (turned to this step's heading) mixed "
        "into its answer here, where it was asked at both steps (0: each answer on its own)",
    )
    junction_model_file: str = field(
        metadata={"doc": "the junction guide's ONNX file; relative paths start at the repo"}
    )


@dataclass(frozen=True)
class DivergenceConfig:
    """Divergence analysis and its classification (app/perception/divergence.py)."""

    overlap_widths: float = bounded(0.3, 5.0, "two traces closer than this overlap")
    pair_agreement: float = bounded(
        0.0,
        1.0,
        "two traces that end at each other's connectors are a resolved pair only when each "
        "lies within overlap_widths of the other for at least this share of its length (0: "
        "the ends alone, the paper's rule)",
    )
    min_overlap_widths: float = bounded(
        0.0, 50.0, "an overlap shorter than this is a crossing, not a shared stretch"
    )
    merge_widths: float = bounded(0.0, 50.0, "divergence points closer than this are one")
    shared_line_widths: float = bounded(
        0.0,
        5.0,
        "two traces count as having shared a cable next to their point only where their median "
        "distance there is at most this (0: no check)",
    )
    shared_check_widths: float = bounded(
        1.0, 100.0, "the stretch next to a point over which that distance is taken"
    )
    snap_reach_widths: float = bounded(
        0.0,
        10.0,
        "a point moves to where untraced cable comes this near the stretch its two traces "
        "shared (0: points stay where the traces part)",
    )
    snap_span_widths: float = bounded(
        1.0, 200.0, "how far along the shared stretch from the point untraced cable is looked for"
    )
    parting_run_widths: float = bounded(
        0.0,
        200.0,
        "a parting counts after the two traces ran together this far (0: partings are off)",
    )
    contact_widths: float = bounded(
        0.5, 5.0, "a resolved pair's path and another trace closer than this touch"
    )
    contact_angle_deg: float = bounded(
        0.0,
        90.0,
        "a resolved pair's path that touches another trace at no more than this angle gets a "
        "point there (0: contacts are off)",
    )
    density_radius_widths: float = bounded(
        1.0, 100.0, "rho(d) counts the cables within this radius of d (r)"
    )
    cluster_min_cables: int = bounded(2, 50, "rho(d) at least this is a cluster (tau_c)")


@dataclass(frozen=True)
class UntracedConfig:
    """Cable in the picture that no trace covers (app/perception/untraced.py)."""

    cover_widths: float = bounded(
        0.3, 5.0, "a trace covers the cable's centre line within this distance of it"
    )
    min_stretch_widths: float = bounded(
        0.0, 100.0, "an uncovered stretch shorter than this is a skeleton's spur, not cable"
    )
    hub_margin_widths: float = bounded(
        0.0, 50.0, "the skeleton within this distance of a hub or connector is not counted"
    )
    warn_share: float = bounded(
        0.0, 1.0, "a warning says so when at least this share of the cable is untraced"
    )


@dataclass(frozen=True)
class RedrawConfig:
    """The answer drawn again from noisy copies of the image (app/perception/redraws.py)."""

    copies: int = bounded(
        0, 16, "trace this many noisy copies too and keep the least untraced answer (0: off)"
    )
    noise_grey_levels: float = bounded(0.1, 20.0, "the copies' Gaussian noise, grey levels")
    seed: int = bounded(0, 2**31 - 1, "the copies' noise comes from this seed")
    tie_share: float = bounded(
        0.0,
        1.0,
        "draws whose untraced share is within this of the least are tied, and of those the one "
        "with the fewest backward disagreements is kept (0: exact ties only)",
    )
    backward_check: bool = field(
        metadata={
            "doc": "break ties by the junction guide asked along the traces run backwards "
            "(needs the guide; false: the least untraced draw)"
        }
    )
    disagreement_deg: float = bounded(
        0.0, 90.0, "the guide's best heading this far from the reversed trace's way disagrees"
    )
    disagreement_ratio: float = bounded(
        1.0, 1000.0, "... when it is at least this many times as probable as that way"
    )
    workers: int = bounded(
        1,
        64,
        "processes tracing a picture's draws side by side, the caller's among them, at most "
        "one per CPU core (1: one after another)",
    )


@dataclass(frozen=True)
class SecondTryConfig:
    """Second tries along the other branch at divergence points
    (app/perception/second_tries.py)."""

    passes: int = bounded(
        0, 10, "passes over the divergence points, until one keeps nothing (0: no second tries)"
    )
    branches: int = bounded(1, 4, "other branches tried at a point, best covered first")
    connector_ends_too: bool = field(
        metadata={"doc": "traces that ended at a connector get second tries too"}
    )
    probe_widths: float = bounded(1.0, 10.0, "a branch has cable this far ahead of the point")
    min_coverage: float = bounded(0.5, 1.0, "the share of that probe on cable")
    min_turn_deg: float = bounded(
        5.0, 90.0, "a branch differs from the one the trace took by at least this"
    )
    max_turn_deg: float = bounded(
        10.0, 150.0, "branches are looked for this far either side of the way the trace came in"
    )
    pair_agreement: float = bounded(
        0.0,
        1.0,
        "a resolved pair counts when each trace lies on the other for at least this share",
    )
    untraced_gain: float = bounded(
        0.0, 0.2, "a try is kept when it leaves at least this share of the cable less untraced"
    )


@dataclass(frozen=True)
class PlanConfig:
    """Motion plans in pixels: the Cable Distance Transform, its ridges, Divergence Push and
    Cluster Dilation (app/perception/cable_distance.py, push_plan.py, dilation_plan.py)."""

    gripper_clearance_widths: float = bounded(
        0.2,
        10.0,
        "d_safe: the gripper's width, kept clear of every cable except at the divergence point "
        "(about 12 px at 1080p, where the 4 mm cables measure about 12 px); the cell calibration "
        "sets it",
    )
    ridge_sigma_min_widths: float = bounded(
        0.2, 5.0, "smallest Gaussian scale of the ridge (Frangi) filter on the distance map"
    )
    ridge_sigma_max_widths: float = bounded(
        0.2, 10.0, "largest Gaussian scale of the ridge (Frangi) filter on the distance map"
    )
    ridge_sigma_count: int = bounded(
        1, 10, "ridge filter scales, evenly spaced from min to max (one: the min alone)"
    )
    ridge_threshold: float = bounded(
        0.0, 1.0, "a ridge has vesselness above this share of the window's maximum (tau_r)"
    )
    push_search_radius_widths: float = bounded(
        2.0, 200.0, "the push starts within this distance of the divergence point"
    )
    push_beyond_share: float = bounded(
        0.05, 1.0, "the push goes on beyond d for this share of its approach's length"
    )
    dilation_open_widths: float = bounded(
        0.2, 20.0, "open space is farther than this from any cable (tau_o; at least d_safe)"
    )
    dilation_min_area_widths2: float = bounded(
        0.0, 10000.0, "an open region smaller than this leaves no room for the gripper (alpha_min)"
    )
    dilation_max_area_widths2: float = bounded(
        0.0, 100000.0, "an open region larger than this is bare table, not a gap (alpha_max)"
    )
    dilation_window_widths: float = bounded(
        1.0, 200.0, "open regions are measured within this distance of the cluster point"
    )
    dilation_search_radius_widths: float = bounded(
        1.0, 100.0, "the gripper goes down within this distance of the cluster point"
    )
    hub_clearance_widths: float = bounded(
        0.0,
        50.0,
        "a dilation's p* keeps this far from every hub and connector plug: the open fingers' "
        "reach (25 mm, about 6 widths of a 4 mm cable), so that turning they neither hit a "
        "hub nor shove cables onto its plugs (pushes keep d_safe from them)",
    )
    dilation_where_no_push: bool = field(
        metadata={
            "doc": "a tangential point where no push can be planned gets a Cluster Dilation "
            "plan there when one fits (false: no plan, the paper's rule)"
        }
    )


@dataclass(frozen=True)
class ObjectsConfig:
    """Foreground objects lying on the cables, and which cables they hide
    (app/perception/objects.py)."""

    work_cable_width_px: float = bounded(
        1.5,
        12.0,
        "objects are looked for on a copy shrunk by a whole factor, to cables about this wide",
    )
    fallback_width_long_side_share: float = bounded(
        0.0005,
        0.05,
        "with no cable in the image, a cable width is taken as this share of the long side",
    )
    smooth_sigma_widths: float = bounded(
        0.0, 2.0, "Gaussian smoothing of the colour image before it is compared with the table"
    )
    table_window_fraction: float = bounded(
        0.05, 1.0, "the table's colour is a median over windows this share of the long side"
    )
    min_difference_spread_ratio: float = bounded(
        1.0,
        50.0,
        "a pixel differs from the table when its colour distance is this many times the "
        "table's typical distance (noise and texture)",
    )
    min_difference_levels: float = bounded(
        0.0, 255.0, "and at least this colour distance (RGB, grey levels)"
    )
    opening_widths: float = bounded(
        2.0, 50.0, "an object contains a disc this wide (removes cables, even several abreast)"
    )
    min_area_widths2: float = bounded(
        0.0, 100000.0, "an object covers at least this area, in square cable widths"
    )
    max_area_fraction: float = bounded(0.001, 1.0, "an object covers at most this image share")
    hub_margin_widths: float = bounded(
        0.0, 50.0, "nothing within this distance of a hub is an object (the hub and its plugs)"
    )
    hub_like_min_rectangularity: float = bounded(
        0.3,
        1.0,
        "a region darker than the table that fills at least this share of its rectangle is a "
        "hub the hub stage missed, not an object",
    )
    max_edge_share: float = bounded(
        0.0,
        1.0,
        "just outside an object the table is back to its own colour: the ring's median "
        "distance is at most this share of the object's (a blotch of the table fades out)",
    )
    occlusion_ring_widths: float = bounded(
        0.2, 20.0, "a cable enters an object when cable pixels lie this close outside it"
    )
    occlusion_near_widths: float = bounded(
        0.0, 20.0, "a trace that comes this close to an object (or ends there) runs under it"
    )


@dataclass(frozen=True)
class PerceptionConfig:
    """All perception settings; load with :func:`load_perception_config`."""

    segmentation: SegmentationConfig
    hubs: HubConfig
    tracer: TracerConfig
    divergence: DivergenceConfig
    untraced: UntracedConfig
    redraws: RedrawConfig
    second_tries: SecondTryConfig
    plans: PlanConfig
    objects: ObjectsConfig

    def with_segmentation(self, **changes: Any) -> PerceptionConfig:
        """This config with some segmentation settings changed."""
        return replace(self, segmentation=replace(self.segmentation, **changes))


def _merge(base: Any, override: Any, where: str) -> Any:
    """``override`` laid over ``base``, section by section."""
    if override is None:
        return base
    if not isinstance(override, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(override).__name__}")
    merged = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            merged[key] = _merge(base[key], value, f"{where}.{key}")
        else:
            merged[key] = value
    return merged


def load_perception_config(path: str | Path | None = None) -> PerceptionConfig:
    """The shipped ``robot_config/perception.yaml``, with the file at ``path`` (if any) laid
    over it: a user's file holds only the keys it changes. Everything is validated."""
    base = read_yaml(DEFAULT_PERCEPTION_CONFIG)
    if path is None:
        return build_section(PerceptionConfig, base, str(DEFAULT_PERCEPTION_CONFIG))
    p = Path(path)
    return build_section(PerceptionConfig, _merge(base, read_yaml(p), str(p)), str(p))
