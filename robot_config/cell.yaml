# TRACE simulated cell: table, hubs, cables, objects and physics of the pybullet world.
# Loaded and validated by app/sim/cell_config.py: every key is required; unknown keys, wrong
# types and out-of-range values are refused. Lengths in metres, masses in kg, colours as RGB
# in 0..1. World frame as robot_config/robot.yaml: x forward from the robot, y to its left,
# z up, the robot base at the origin.

table:
  # height of the table top; must equal robot.yaml table.surface_z_m [-1..2]
  surface_z_m: 0.20
  # the table box: its centre in x and y, its size, its thickness [0.05..5], [0.005..0.5]
  centre_x_m: 0.45
  centre_y_m: 0.0
  size_x_m: 0.80
  size_y_m: 1.40
  thickness_m: 0.03
  # a dark table [0..1]
  colour_rgb: [0.11, 0.11, 0.12]
  lateral_friction: 0.6

# The cable workspace on the table (5,500 cm^2), 0.15 m in front of the robot, centred on y = 0.
workspace:
  x_min_m: 0.15
  x_max_m: 0.70
  y_min_m: -0.50
  y_max_m: 0.50

hubs:
  # a hub's long side (along which connectors sit) and its short side [0.01..0.3]
  along_m: 0.08
  across_m: 0.05
  height_m: 0.03
  colour_rgb: [0.03, 0.03, 0.035]
  # layouts with at least this many cables get four hubs (two per side), others two [2..20]
  four_hubs_from_cables: 6
  # a plug at every connector, reaching from the hub's inner edge into the workspace
  plug_length_m: 0.015
  plug_width_m: 0.009
  plug_height_m: 0.007
  plug_colour_rgb: [0.72, 0.72, 0.72]

cable:
  # nominal length: the layout is scaled so that the generator's nominal cable has it [0.2..5]
  length_m: 1.8
  diameter_m: 0.004
  # capsule links, about this long (each cable's links are made equal) [0.002..0.05]
  link_length_m: 0.02
  mass_per_m_kg: 0.05
  lateral_friction: 0.8
  # rolling and spinning friction keep round links from rolling away [0..0.1]
  rolling_friction: 0.0001
  spinning_friction: 0.0001
  linear_damping: 0.5
  angular_damping: 0.9
  # bending stiffness: a soft point-to-point constraint from each link's centre to the centre
  # of the link two further on, holding the laid-out bend up to this force (0 = limp) [0..10]
  bend_max_force_n: 0.005
  # vertical gap left under each link when laid, and between crossing cables [0..0.005]
  lay_gap_m: 0.0002
  # white cables
  colour_rgb: [0.93, 0.93, 0.92]

objects:
  # foreground objects, when the scene is cluttered: how many [0..10]
  count_min: 3
  count_max: 4
  # footprint size (box sides, cylinder diameter) and height, drawn uniformly; the
  # footprint fits between the open fingers of the YuMi gripper (50 mm) [0.005..0.3]
  size_min_m: 0.02
  size_max_m: 0.035
  height_min_m: 0.015
  height_max_m: 0.04
  mass_kg: 0.04
  lateral_friction: 0.7
  # rolling and spinning friction (pybullet's, metres): without them a cylinder that lands on
  # its side rolls off the table, gaining speed as it goes, and never comes to rest [0..0.1]
  rolling_friction: 0.0005
  spinning_friction: 0.0005
  # share of the objects that are cylinders, the rest are boxes [0..1]
  cylinder_share: 0.4
  # dropped from this high above the cable they lie on [0..0.1]
  drop_height_m: 0.01
  # an object's centre stays this far from the hubs and from other objects [0..0.5]
  clearance_m: 0.09
  # soft colours, one drawn per object [0..1]
  colours_rgb:
    - [0.85, 0.55, 0.50]
    - [0.55, 0.70, 0.85]
    - [0.60, 0.80, 0.60]
    - [0.85, 0.78, 0.50]
    - [0.75, 0.62, 0.82]

background:
  # "background" clutter: table texture amplitude, grey levels [0..100]
  texture_strength: 18.0
  # size of the texture's blotches [0.001..0.5]
  blotch_size_m: 0.04
  # distractors lying on the table, at least the clearance from every cable (twice that from
  # hubs and each other) [0..20], [0..0.2]: how many, drawn uniformly
  distractor_count_min: 3
  distractor_count_max: 6
  distractor_clearance_m: 0.015
  # white cable ties (thin strips, smallest and largest length) [0.005..0.3], [0.001..0.02]
  tie_length_m: [0.04, 0.09]
  tie_width_m: 0.004
  tie_colour_rgb: [0.93, 0.93, 0.92]
  # pale labels (smallest and largest side) [0.005..0.1]
  label_size_m: [0.012, 0.03]
  label_colour_rgb: [0.86, 0.84, 0.74]
  # dark screw heads [0.001..0.02]
  screw_diameter_m: 0.006
  screw_colour_rgb: [0.30, 0.30, 0.33]

simulation:
  # fixed time step and solver iterations [0.0005..0.02], [1..500]
  timestep_s: 0.004
  solver_iterations: 50
  # friction as a cone (true, pybullet's default) or as a pyramid of two directions (false:
  # the cone took about a quarter of the time of a tier-4 scene's steps)
  cone_friction: false
  # contact points are kept up to this far apart, and every body's box is padded by it in
  # the broadphase (with pybullet's 0.02 m each cable link's box overlaps many others)
  # [0.0005..0.05]
  contact_breaking_threshold_m: 0.005
  gravity_m_s2: 9.81
  # simulated time to settle the cables, and again after the objects are dropped [0..10]
  settle_time_s: 1.0
  # free space: once no cable link or object has moved rest_motion_m over rest_window_s (at
  # rest: they jitter by far less), and while no moving robot link's box comes within
  # free_space_clearance_m of another body's, the robot's moves pass without physics (arms set
  # along their trajectories, the clock going on): a step would leave the resting cables as
  # they are. A clearance of 0 simulates every step. [0..0.5], [0.001..2], [0..0.01]
  free_space_clearance_m: 0.01
  rest_window_s: 0.1
  rest_motion_m: 0.0005

render:
  # light direction (towards the light, world frame), and the tiny renderer's coefficients
  light_direction: [0.3, 0.4, 1.0]
  ambient: 0.55
  diffuse: 0.45
  specular: 0.05
  # cable tube shading: brightness at the rim and at the top, relative to its colour [0..1]
  cable_rim_brightness: 0.55
  cable_top_brightness: 1.0
  # sensor noise, grey levels [0..20]
  noise_sigma: 1.5

robot:
  # the YuMi, loaded into the world only when asked (relative to this file)
  urdf_file: yumi.urdf
  # parked out of the camera's view: arms raised and folded back (controller numbering
  # joint_1 .. joint_7, within the URDF's limits; the left arm mirrors the right)
  park_right_rad: [0.0, -2.2, 0.5, 0.0, 0.5, 0.0, 0.0]
  park_left_rad: [0.0, -2.2, 0.5, 0.0, 0.5, 0.0, 0.0]
