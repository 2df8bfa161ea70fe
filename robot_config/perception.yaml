# TRACE perception thresholds. Every pixel quantity is in cable widths (*_widths) and is
# turned into pixels with the cable width measured from each image. Loaded and validated
# by app/config.py: unknown keys, wrong types and out-of-range values are refused.
# A file given with --config only needs the keys it changes.

segmentation:
  # learned (the ONNX network), classical (top-hat and local threshold) or auto (see README: The learned segmenter)
  segmenter: auto
  # the learned segmenter's ONNX file; relative paths start at the repo
  model_file: app/perception/models/cable_segmenter.onnx
  # the learned segmenter sees the image shrunk to at most this long side [128..4096]
  learned_long_side_px: 960
  # a pixel is cable where the learned probability exceeds this [0.05..0.95]
  learned_threshold: 0.5
  # CPU threads onnxruntime may use for the network [1..64]
  learned_threads: 1
  # auto: the classical mask unless more than this share of it lies off the learned [0..1]
  auto_max_foreign_share: 0.02
  # give both segmenters a grey picture where the cables or the table are coloured (the
  # learned one was trained on grey cables on grey tables, and takes coloured things for
  # clutter); false: always the picture as it is
  grey_for_colour: true
  # coloured cables: more than this share of their difference from the table is colour [0..1]
  min_colour_share: 0.5
  # a coloured table (wood, a green cutting mat): more than this share of its typical colour
  # is not grey; dark cables on one get the grey picture too [0..1]
  min_table_colour_share: 0.1
  # coloured cables whose difference from the table is less than this share brightness (red
  # on a green mat): the grey picture adds their colour difference [0..1]
  min_brightness_share: 0.6
  # long side of the downscaled copy on which the cable width is first probed [256..4096]
  probe_long_side_px: 960
  # images are processed at a scale where cables are about this wide [3..20]
  working_cable_width_px: 6.0
  # side of the background (top-hat) kernel, in cable widths [2..20]
  background_kernel_widths: 4.0
  # Gaussian pre-smoothing, in cable widths [0..2]
  denoise_sigma_widths: 0.15
  # cable contrast must exceed this many times the noise level [1..50]
  min_contrast_noise_ratio: 4.0
  # a cable's contrast is at least this share of the cables' typical contrast [0..1]
  min_global_contrast_ratio: 0.3
  # mask components smaller than this many square widths are dropped [0..1000]
  min_component_area_widths2: 10.0
  # a kept component must be at least this many widths long [1..100]
  min_component_elongation: 2.5

hubs:
  # hub's short side, in cable widths [1..200]
  min_short_side_widths: 4.0
  # hub area at most this image fraction [0.001..0.5]
  max_area_fraction: 0.08
  # hub's long side over its short side [1..20]
  max_aspect_ratio: 4.0
  # hub area over its bounding-box area [0.3..1]
  min_rectangularity: 0.88
  # hub must be darker than the table by this many noise levels [0.5..50]
  min_darkness_noise_ratio: 3.0
  # a connector is cable within this distance of the hub's border [0.1..5]
  contact_band_widths: 0.5
  # a cable ending this close to a hub, pointing at it, is plugged into it [0..20]
  plug_gap_widths: 4.0
  # share of the first three widths out from a connector that must be cable [0..1]
  min_connector_score: 0.45
  # a connector's extent along the hub border, at most [1..20]
  max_connector_extent_widths: 4.0
  # two connectors on one hub are at least this far apart [0.5..20]
  min_connector_spacing_widths: 1.5
  # a free cable end (no hubs) is the tip of a branch at least this long [0.5..50]
  free_end_min_branch_widths: 3.0

tracer:
  # step length, in cable widths [0.2..3]
  step_widths: 0.8
  # a start off the cable moves to the nearest cable pixel within this distance [0.5..10]
  start_snap_widths: 4.0
  # how far ahead each heading is tested [0.5..10]
  lookahead_widths: 4.0
  # largest heading change in one step [5..90]
  max_turn_deg: 40.0
  # candidate headings tested per step [3..91]
  n_headings: 17
  # cost of a heading change, per rad^2 [0..100]
  bend_weight: 1.2
  # cost of a heading whose line runs back through here along another cable [0..5]
  through_line_penalty: 0.5
  # fraction of a ray on cable to continue [0.05..1]
  min_coverage: 0.6
  # longest gap bridged along the heading [0..30]
  max_gap_widths: 4.0
  # a cross-section wider than this many widths is a crossing: no recentring [1.1..5]
  junction_width_ratio: 1.3
  # a cross-section up to this many widths is two cables side by side: keep lane [1..5]
  lane_width_ratio: 2.6
  # fraction of the offset corrected per step [0..1]
  recentre_gain: 0.5
  # smoothing of the curvature estimate [0..0.99]
  curvature_memory: 0.6
  # a trace ends at a connector when it comes this close [0.5..10]
  arrive_radius_widths: 2.0
  # a trace reaches no connector before it is this many widths long [0..1000]
  min_cable_widths: 10.0
  # may a cable link two connectors of one hub (false: hub to hub only, as in the cell)
  same_hub_pairs: false
  # times a trace that ended at another plug of its own hub is traced again with that plug
  # closed, kept only if it then reaches another hub's connector [0..5]
  own_hub_retries: 2
  # only a trace back at its own hub within this many widths of trace is traced again: a
  # longer one followed another cable back to its plug [0..1000]
  own_hub_retry_widths: 40.0
  # a trace is at most this many times the total cable length in the mask [1..10]
  max_length_factor: 1.5
  # times a trace may pass one place at one heading [1..20]
  max_revisits: 2
  # where another cable comes near, the learned junction guide's log-probability of each
  # heading is added to its score with this weight. With the smoothing below it gains on
  # every look measured: our renders (plain, flat, cluttered, dark on light), the simulated
  # cell's and the four foreign samples, for about twice the time per cable (README, "The
  # junction guide"). 0: off, the tracer alone [0..20]
  junction_guide_weight: 1.0
  # where the guide was asked at the step before too, this share of that answer (read at the
  # same directions on the table) is mixed into its answer here: one stray answer then turns
  # the trace less (README, "The junction guide"). 0: each answer on its own [0..0.9]
  junction_guide_smoothing: 0.5
  # the guide's ONNX file (app/perception/junction_model.py); relative to the repo
  junction_model_file: app/perception/models/junction_guide.onnx

divergence:
  # two traces closer than this overlap [0.3..5]
  overlap_widths: 0.7
  # Two traces that end at each other's connectors but ran different ways between them are
  # not one cable traced twice: one of them left its cable and came back onto it. They are a
  # resolved pair only when each lies within overlap_widths of the other for at least this
  # share of its length; else both are reported on their own (each counts from its own end)
  # and the analysis marks where they part. Measured: docs/MEASUREMENTS.md, "Perception"
  # (pairs that ran different ways). 0: the ends alone, the paper's rule [0..1]
  pair_agreement: 0.95
  # an overlap shorter than this is a crossing, not a shared stretch [0..50]
  min_overlap_widths: 3.0
  # divergence points closer than this are one [0..50]
  merge_widths: 3.0
  # Two traces on two cables that touch side by side also come within overlap_widths (about
  # half a width apart) and part where the cables part, each on its own: a point counts only
  # where the two ran on one line over the stretch they shared next to it. Measured with and
  # without: docs/MEASUREMENTS.md, "Perception" (the analysis)
  # their median distance there at most this (0: no check) [0..5]
  shared_line_widths: 0.35
  # over this much of the shared stretch [1..100]
  shared_check_widths: 10.0
  # Where two cables run over each other for a while, the traces join (or part) at one end of
  # that stretch and the wrong one leaves its cable at the other, where that cable goes on
  # alone: cable no trace covers. A point moves along the stretch the two traces shared to
  # where untraced cable comes near it. Measured: docs/MEASUREMENTS.md, "Perception" (the analysis)
  # untraced cable this near the shared stretch (0: points stay where the traces part) [0..10]
  snap_reach_widths: 2.0
  # looked for this far along the shared stretch from the point [1..200]
  snap_span_widths: 25.0
  # Besides the hierarchy's one point per unresolved trace: where it parts from a trace it
  # ran with for this far and, right there, runs onto a third trace or onto cable no trace
  # covers (a switch of cables). Measured with and without: docs/MEASUREMENTS.md, "Perception" (the analysis)
  # a parting counts after the two traces ran together this far (0: partings are off) [0..200]
  parting_run_widths: 6.0
  # Where a resolved pair's path touches another trace (closer than contact_widths, not
  # running over the same cable) at contact_angle_deg or less, the pair may be two traces
  # that took the same wrong branch and met: a point there too. Off: at 30 degrees they
  # added 0.1-1.7 false points per scene for 0-2 catches per tier, and in the closed loop the
  # pushes there did not undo the swaps (docs/MEASUREMENTS.md, "Perception" (the analysis)).
  # a resolved pair's path and another trace closer than this touch [0.5..5]
  contact_widths: 1.5
  # the largest angle of such a touch that gets a point (0: contacts are off) [0..90]
  contact_angle_deg: 0.0
  # rho(d) counts the cables within this radius of d (r) [1..100]
  density_radius_widths: 8.0
  # 4, not 3: with 3, most points of tiers 3 and 4 were clusters (the paper's robot pushed
  # far more often than it dilated), and the closed loop ended lower in the simulated cell,
  # where a dilation's turn drags cables round (docs/MEASUREMENTS.md, "The closed loop")
  # rho(d) at least this is a cluster (tau_c) [2..50]
  cluster_min_cables: 4

untraced:
  # Cable in the picture that no trace covers: skeleton pixels of the mask farther than this
  # from every trace [0.3..5]
  cover_widths: 1.0
  # shorter uncovered stretches are the spurs a skeleton grows where cables cross [0..100]
  min_stretch_widths: 3.0
  # the skeleton runs into plugs and hubs here, not along a cable [0..50]
  hub_margin_widths: 3.0
  # warn at this share of the cable untraced (docs/MEASUREMENTS.md, "Untraced cable": how the percent falls
  # with it) [0..1]
  warn_share: 0.05

redraws:
  # The answer drawn again from copies of the image with a little seeded noise, keeping the
  # draw that leaves the least cable untraced (ties below): about 2-3 points more per tier
  # for 5-6 times the time with 4 copies (docs/MEASUREMENTS.md, "Redraws"). Off by default
  # here (`trace --redraws K` turns it on for one picture); the closed loop has its own
  # setting, robot_config/tree.yaml's redraws (4), which replaces copies there.
  # noisy copies traced besides the image (0: off) [0..16]
  copies: 0
  # the copies' noise, grey levels (2: a change no one can see) [0.1..20]
  noise_grey_levels: 2.0
  # the copies' noise comes from this seed [0..2147483647]
  seed: 0
  # draws whose untraced share is within this of the least one are tied (0.5%, the closed
  # loop's "explained"); most ties are between draws that leave nothing untraced [0..1]
  tie_share: 0.005
  # of tied draws, keep the one where the junction guide, asked along every trace run
  # backwards, would have gone elsewhere at the fewest places (app/perception/backward_check.py;
  # docs/MEASUREMENTS.md, "Redraws"). Needs the guide (tracer.junction_guide_weight > 0);
  # false: the least untraced draw, the earliest on a tie
  backward_check: true
  # a place disagrees where the guide's best heading lies more than this from the way the
  # reversed trace goes on [0..90]
  disagreement_deg: 15.0
  # ... and is at least this many times as probable as that way [1..1000]
  disagreement_ratio: 3.0
  # processes tracing a picture's draws side by side, the caller's among them, at most one
  # per CPU core (1: one after another; app/perception/draw_pool.py). For an episode (run.py,
  # a bench with --workers 1), `trace` on a picture of a megapixel or more, and
  # bench-perception; a bench with --workers K > 1 already keeps K cores busy and traces each
  # picture's draws one after another. The same answer either way [1..64]
  workers: 2

second_tries:
  # Where two traces went apart, each is traced again along the other branch there, and the
  # try is kept when the answer explains more of the picture with it (less untraced cable) and
  # has no fewer agreeing pairs. Off by default: it takes about as long as the tracing itself
  # (the issue allows the analysis half that), and it is not yet a gain everywhere (seed 0 +1
  # point a tier, the foreign samples +0.8, the dark cables' tier 3 -4.7). Measured: docs/MEASUREMENTS.md,
  # "Second tries"
  # passes over the divergence points, until one keeps nothing (0: off) [0..10]
  passes: 0
  # other branches tried at a point, best covered first [1..4]
  branches: 2
  # traces that ended at a connector get second tries too (false: only the traces that got
  # lost, ran into a hub or back to their own hub, looped or left the picture)
  connector_ends_too: true
  # a branch has cable this far ahead of the point [1..10]
  probe_widths: 3.0
  # the share of that probe on cable [0.5..1]
  min_coverage: 0.85
  # a branch differs from the one the trace took by at least this [5..90]
  min_turn_deg: 20.0
  # branches are looked for this far either side of the way the trace came in [10..150]
  max_turn_deg: 75.0
  # a resolved pair counts when each trace lies on the other for at least this share (two
  # traces that end at each other but went different ways between are no evidence) [0..1]
  pair_agreement: 0.8
  # a try is kept when it leaves at least this share of the cable less untraced [0..0.2]
  untraced_gain: 0.005

plans:
  # In the simulated cell a cable width is 4 mm (7.7 px at 1080p); the closed fingers are
  # 16 mm across a push, so a start 1 width from a cable puts a finger's edge on it. 2 widths
  # (no contact at the start) was measured in the closed loop and ended no higher (docs/MEASUREMENTS.md,
  # "The closed loop")
  # d_safe: kept clear of every cable except at the divergence point [0.2..10]
  gripper_clearance_widths: 1.0
  # smallest Gaussian scale of the ridge (Frangi) filter on the distance map [0.2..5]
  ridge_sigma_min_widths: 1.0
  # largest Gaussian scale of the ridge (Frangi) filter on the distance map [0.2..10]
  ridge_sigma_max_widths: 1.0
  # ridge filter scales, evenly spaced from min to max (one: the min alone) [1..10]
  ridge_sigma_count: 1
  # a ridge has vesselness above this share of the window's maximum (tau_r) [0..1]
  ridge_threshold: 0.3
  # the push starts within this distance of the divergence point [2..200]
  push_search_radius_widths: 30.0
  # the push goes on beyond the divergence point for this share of its approach's length
  # (1: the same distance, the paper's push) [0.05..1]
  push_beyond_share: 1.0
  # open space is farther than this from any cable (tau_o; at least d_safe) [0.2..20]
  dilation_open_widths: 1.6
  # an open region smaller than this leaves no room for the gripper (alpha_min) [0..10000]
  dilation_min_area_widths2: 1.0
  # an open region larger than this is bare table, not a gap (alpha_max) [0..100000]
  dilation_max_area_widths2: 200.0
  # open regions are measured within this distance of the cluster point [1..200]
  dilation_window_widths: 16.0
  # the gripper goes down within this distance of the cluster point [1..100]
  dilation_search_radius_widths: 8.0
  # a dilation's p* keeps this far from every hub and connector plug: the open fingers' reach
  # (25 mm, about 6 widths of a 4 mm cable), so that turning they neither hit a hub nor
  # shove cables onto its plugs (pushes keep d_safe from them) [0..50]
  hub_clearance_widths: 7.0
  # a tangential point where no push can be planned (every push would run over another
  # cable) gets a Cluster Dilation plan there when one fits; false: no plan there, the
  # paper's rule (docs/MEASUREMENTS.md, "A dilation where no push fits")
  dilation_where_no_push: false

objects:
  # objects are looked for on a copy shrunk by a whole factor, to cables about this wide
  # [1.5..12]
  work_cable_width_px: 4.0
  # with no cable in the image, a cable width is taken as this share of the image's long
  # side [0.0005..0.05]
  fallback_width_long_side_share: 0.0047
  # Gaussian smoothing of the colour image before it is compared with the table [0..2]
  smooth_sigma_widths: 0.3
  # the table's colour is a median over windows this share of the long side [0.05..1]
  table_window_fraction: 0.25
  # a pixel differs from the table when its colour distance is this many times the table's
  # typical distance (noise and texture) [1..50]
  min_difference_spread_ratio: 4.0
  # and at least this colour distance (RGB, grey levels) [0..255]
  min_difference_levels: 10.0
  # an object contains a disc this wide (removes cables, even several abreast) [2..50]
  opening_widths: 4.0
  # an object covers at least this area, in square cable widths [0..100000]
  min_area_widths2: 12.0
  # an object covers at most this image share [0.001..1]
  max_area_fraction: 0.25
  # nothing within this distance of a hub is an object (the hub and its plugs) [0..50]
  hub_margin_widths: 5.0
  # a region darker than the table that fills at least this share of its rectangle is a hub
  # the hub stage missed, not an object [0.3..1]
  hub_like_min_rectangularity: 0.8
  # just outside an object the table is back to its own colour: the ring's median distance
  # is at most this share of the object's (a blotch of the table fades out) [0..1]
  max_edge_share: 0.4
  # a cable enters an object when cable pixels lie this close outside it [0.2..20]
  occlusion_ring_widths: 2.0
  # a trace that comes this close to an object (or ends there) runs under it [0..20]
  occlusion_near_widths: 2.0
