# TRACE robot cell: the YuMi, its table, its limits. Loaded and validated by
# app/robot/robot_config.py: every key is required; unknown keys, wrong types and
# out-of-range values are refused. Lengths in metres, angles in radians, all positions in the
# world frame of robot_config/yumi.urdf: x forward from the robot, y to the robot's left,
# z up; the robot's foot (yumi_base_link) sits at z = 0.1.
#
# Cell layout: the robot stands on its own stand at the middle of one long side of the table,
# facing it; the table top is 0.1 m above the robot's foot and its near edge is 0.15 m in
# front of the robot's base origin. The arms reach the workspace below from above.

# the robot model, relative to this file
urdf_file: yumi.urdf
# trajectory sample period: EGM streams joint targets at 250 Hz [0.001..0.1]
control_period_s: 0.004

table:
  # height of the table top [-1..2]
  surface_z_m: 0.20

# Every TCP sample of every motion stays inside this region: a convex footprint on the
# table, its corners (x, y) in order round it, between z_min_m and z_max_m. It is the part
# of the 0.55 x 1.0 m cable area (x 0.15-0.70, y -0.50-0.50) that one arm or the other
# reaches with the gripper pointing down at every yaw, from the push height up to z_max_m
# (checked by tests/robot/test_kinematics.py), about 2 cm inside the reach that
# `python run.py reach` measures (it suggests a footprint for another cell): the
# far edge lies 0.67-0.68 m out in the middle (|y| <= 0.2) and falls off to 0.51 m at the
# side edges; the far corners beyond it are out of both arms' reach. 4,600 cm^2.
workspace:
  footprint_xy_m:
    - [0.15, -0.50]
    - [0.49, -0.50]
    - [0.57, -0.40]
    - [0.62, -0.30]
    - [0.65, -0.20]
    - [0.65, 0.20]
    - [0.62, 0.30]
    - [0.57, 0.40]
    - [0.49, 0.50]
    - [0.15, 0.50]
  # at most the contact floor (table top + push height)
  z_min_m: 0.20
  z_max_m: 0.45

floor:
  # free moves keep the TCP (the fingertips) at least this high above the table [0..0.5]
  free_move_clearance_m: 0.03
  # contact moves (pushes) may go down to this height above the table, no lower; cables are
  # about 4 mm thick, so a push aims a little above this floor (IK and line tolerances are
  # up to a millimetre) and below the cables' middle [0..0.1]
  push_height_m: 0.001

# Trajectory limits per joint, controller numbering (joint 7 is the controller's first
# external axis), the same for both arms. Velocities are about a third of the URDF's
# (3.14 rad/s for joints 1, 2, 3, 7; 6.98 rad/s for 4, 5, 6): conservative defaults.
joint_limits:
  joint_1: {max_velocity_rad_s: 1.0, max_acceleration_rad_s2: 4.0, max_jerk_rad_s3: 40.0}
  joint_2: {max_velocity_rad_s: 1.0, max_acceleration_rad_s2: 4.0, max_jerk_rad_s3: 40.0}
  joint_3: {max_velocity_rad_s: 1.0, max_acceleration_rad_s2: 4.0, max_jerk_rad_s3: 40.0}
  joint_4: {max_velocity_rad_s: 2.0, max_acceleration_rad_s2: 8.0, max_jerk_rad_s3: 80.0}
  joint_5: {max_velocity_rad_s: 2.0, max_acceleration_rad_s2: 8.0, max_jerk_rad_s3: 80.0}
  joint_6: {max_velocity_rad_s: 2.0, max_acceleration_rad_s2: 8.0, max_jerk_rad_s3: 80.0}
  joint_7: {max_velocity_rad_s: 1.0, max_acceleration_rad_s2: 4.0, max_jerk_rad_s3: 40.0}

cartesian:
  # the safety gate refuses any motion whose TCP moves faster than this [0.01..1.5]
  tcp_speed_limit_m_s: 0.3
  # straight-line (push) moves: TCP speed, acceleration and jerk along the line
  line_speed_m_s: 0.05
  line_acceleration_m_s2: 0.5
  line_jerk_m_s3: 5.0
  # IK waypoints along a line are at most this far apart [0.0005..0.05]
  line_waypoint_spacing_m: 0.005
  # a line move whose TCP leaves the line by more than this is refused [1e-5..0.01]
  line_deviation_tolerance_m: 0.001

# The posture IK prefers (its null-space pull) and home: each TCP 0.10 m above the table at
# x 0.35 m, 0.20 m to its side, gripper pointing down (yaw 180 deg), elbow out, wrist bent
# (joint 5 about 60 deg) well away from the wrist singularity at joint 5 = 0, where pushes
# across the table would otherwise slow down or fail. Controller numbering.
nominal_posture:
  right:
    joint_1_rad: 0.563
    joint_2_rad: -1.107
    joint_3_rad: 1.000
    joint_4_rad: -1.828
    joint_5_rad: 1.070
    joint_6_rad: 0.977
    joint_7_rad: -0.897
  left:
    joint_1_rad: -0.563
    joint_2_rad: -1.107
    joint_3_rad: 1.000
    joint_4_rad: 1.828
    joint_5_rad: 1.070
    joint_6_rad: -0.977
    joint_7_rad: 0.897

collision:
  # the two arms' link capsules stay at least this far apart [0..0.5]
  min_arm_distance_m: 0.05

ik:
  # converged when the TCP is within these of the target [1e-6..0.01], [1e-5..0.1]
  position_tolerance_m: 0.0001
  orientation_tolerance_rad: 0.001
  # iterations per attempt [1..10000]
  max_iterations: 100
  # after the warm start and the nominal posture, attempts from this many postures drawn
  # uniformly over the joint ranges (mirrored for the left arm) [0..50]
  restarts: 10
  # seed of those postures' generator; with it the restarts cover the workspace [0..2^31-1]
  restart_seed: 7
  # damping of the least-squares step [1e-6..1]
  damping: 0.02
  # one radian of orientation error weighs as much as this many metres [0.01..10]
  orientation_weight_m: 0.3
  # share of the distance to the nominal posture pulled back per iteration (null space) [0..1]
  nullspace_gain: 0.3
  # within tolerance, iterations go on until the pull's step is below this [1e-6..0.1]
  nullspace_tolerance_rad: 0.001
  # largest joint change per iteration [0.01..1]
  max_step_rad: 0.3

safety:
  # a motion must start within this of the arm's current joints [0..0.5]
  start_tolerance_rad: 0.01

# The skills (skills/): heights above the floors above, and the steps of their motions.
skills:
  # pushes and dilations run this far above the contact floor: fingertips 1.5 mm above the
  # table, below the 4 mm cables' middle, so that they push cables rather than ride over them
  # [0..0.01]
  push_clearance_m: 0.0005
  # the gripper approaches and leaves this far above the free-move floor [0..0.2]
  approach_clearance_m: 0.02
  # a ridge-following push is cut into straight lines about this long [0.001..0.05]
  ridge_waypoint_m: 0.01
  # a dilation turns the wrist this far one way and back (half a turn; 0: it opens the
  # fingers and lifts them without turning) [0..3.2]
  dilation_turn_rad: 3.14159
  # a grasp goes at most this close to the contact floor [0..0.01]
  grasp_clearance_m: 0.0015
  # a grasped object is carried this far above its own height [0..0.2]
  lift_clearance_m: 0.03
  # the overhead image gives no depth, so every object is grasped as if it were this tall: at
  # half this height above the table, which lies within every object at least this tall (the
  # cell's objects are 15-40 mm), and carried clear of the tallest [0.005..0.2]
  declutter_object_height_m: 0.015
