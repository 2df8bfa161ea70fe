# TRACE's behaviour tree and its episodes. Loaded and validated by app/tree/tree_config.py:
# every key is required; unknown keys, wrong types and out-of-range values are refused.
# Pixel quantities are in cable widths (*_widths), measured from each image.

# T_max: an episode ends after this many steps (primitives) at the latest [1..100]
max_steps: 10
# an episode also ends where the traces explain the picture: at most this share of its
# cable on no trace (app/perception/untraced.py) and no object hiding a cable (but for one no
# declutter could take off earlier in the episode), even with pairs left unresolved. 0 turns it off: the paper's rule alone, resolved pairs or T_max.
# Measured in the simulated cell (README, "When to stop"): over 96 trials it was not picked on
# (seeds 23, 24, 27 and 29 without objects, 26 and 30 with them), 0.005 ended 2.5 points
# higher a trial on average than the paper's rule alone (-0.4, +4.3, +12.8, -1.5 and +2.6 by
# set), after a sixth to about half of the primitives, in far less time [0..1]
explained_max_untraced_share: 0.005
# ... from this step on: 0 from the first picture, 1 once the tree has acted once (a step is
# a primitive: a push, a dilation or a declutter); before it an explained picture is acted
# on like any other. Measured without objects over 108 trials of seeds 36-40 (README, "When
# to stop"), 1 ended +0.4 / +3.3 / +5.1 / -3.1 points a trial on tiers 1-4 against 0
# (+1.5 on average, +0.7 on the 96 it was not noticed on), for about one primitive more [0..100]
explained_from_step: 1
# each step's picture is traced with this many noisy copies too (2 grey levels of seeded
# noise), and the draw that leaves the least cable untraced is kept, ties broken by the
# junction guide asked along the traces run backwards (perception's redraws, README
# "Redraws"; in the closed loop this replaces perception's redraws.copies, for the one-way
# baseline too). Each step's perception takes about five times as long; in the simulated
# cell over 52 trials of seeds 29, 30 and 35 the episodes ended 3.1 points higher on average
# (+3.7, +2.1 and +2.9 by set), most of them at their first picture (README, "When to
# stop"). 0: each picture traced once [0..16]
redraws: 4
# two primitives closer than this are at the same place [0.5..50]
same_place_widths: 8.0
# a primitive runs at most this often at the same place, and never again there once a run
# changed no trace [1..10]
attempts_per_place: 2
# a divergence point unblocks the unresolved traces that pass within this distance [0.5..20]
unblock_radius_widths: 2.0
# a declutter takes up to this many objects in one step, one per arm [1..2]
objects_per_declutter: 2
# a dropped object's outline stays this far from every cable, hub and other object [0..50]
drop_clearance_widths: 3.0
# drop points are searched on a grid over the workspace with this spacing, metres
# [0.005..0.2]
drop_grid_m: 0.02
# ... at least this far inside the workspace footprint's edges, metres, so that the arm
# reaches them with room to spare [0..0.2]
drop_margin_m: 0.05
# while a motion runs, the backend's clock is advanced this much between ticks, seconds
# (simulated time in the pybullet cell, a wait on the robot) [0.001..1]
tick_period_s: 0.02
# a step whose motions run longer than this on the backend's clock ends the episode [1..3600]
step_timeout_s: 300.0
