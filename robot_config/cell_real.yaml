# TRACE's real cell: an ABB YuMi (IRB 14000, IRC5, RobotWare 6) and an overhead UVC camera.
# Loaded and validated by app/hardware/real_cell_config.py: every key is required; unknown
# keys, wrong types and out-of-range values are refused. Used by
#   python run.py --backend yumi --config robot_config/cell_real.yaml [--dry-run]
# The controller's one-time setup (RAPID module, EGM devices, options) is in
# robot_config/rapid/SETUP.md.

# The cell's other files, relative to this one.
files:
  robot_file: robot.yaml
  # written by `python run.py calibrate` (the camera's pose over the table and its intrinsics)
  camera_calibration_file: camera_real.yaml
  perception_file: perception.yaml
  tree_file: tree.yaml

# Robot Web Services. TRACE_RWS_URL and TRACE_RWS_USER override these; the password is read
# only from TRACE_RWS_PASSWORD (default: the controller's factory password).
rws:
  # the controller's WAN port (192.168.125.1 is the service port's address; use your cell's)
  url: http://192.168.125.1
  username: Default User
  # one request that takes longer is a fault: the controller stopped answering [0.1..30]
  request_timeout_s: 2.0

# Each arm's RAPID task, mechanical unit, and the UDP port this PC listens on for its EGM
# packets (the controller's UdpUc device for the arm sends there; see SETUP.md).
arms:
  left: {task: T_ROB_L, mechunit: ROB_L, egm_port: 6511}
  right: {task: T_ROB_R, mechunit: ROB_R, egm_port: 6512}

rapid:
  # the module loaded in both tasks (robot_config/rapid/TRACE_EGM.mod)
  module: TRACE_EGM
  # a gripper command must be done within this [0.1..60]
  command_timeout_s: 5.0
  # how often RAPID's variables are read while waiting for it [0.001..1]
  poll_period_s: 0.02

# Streaming joint targets. The controller sends a packet every 4 ms (EGMActJoint's
# \SampleRate:=4 in TRACE_EGM.mod), which must equal robot.yaml's control_period_s.
egm:
  # RAPID must open the EGM session within this after the command [0.1..30]
  start_timeout_s: 2.0
  # no packet for this long (25 cycles): the controller stopped answering, a fault [0.008..5]
  feedback_timeout_s: 0.1
  # more cycles than this missed in a row (80 ms: packets lost, or this PC held up) is a
  # fault [0..1000]
  max_missed_packets: 20
  # the arm must be this close to the trajectory's first sample, per joint [0..0.5]
  start_tolerance_rad: 0.01
  # the first target is held this long: EGMRunJoint's \RampInTime in TRACE_EGM.mod [0..2]
  hold_start_s: 0.2
  # farther than this behind the last target: the arm does not follow (blocked?) [0.001..1]
  max_tracking_error_rad: 0.1
  # the motion has ended when every joint is this close to the goal [1e-5..0.1]
  settle_tolerance_rad: 0.002
  # ... which must happen this soon after the last target [0..30]
  settle_timeout_s: 2.0
  # RAPID must close the session this soon after trace_stop [0.05..30]
  end_timeout_s: 2.0

# Where both arms wait while the camera takes each picture (app/backends/clear_view.py): the
# real camera sees the arms, which at home hang over the workspace. Here each TCP is raised to
# 0.44 m, 0.22 m to its side, at the workspace's near edge (x 0.165 m), with the elbow
# out to the side: every joint and the TCP lie at least 3 cm outside the image, and the moves
# from home and back pass the safety gate (the workspace included). Controller numbering, radians
# (right arm: -30.3, -76.5, 59.9, -20.6, 63.4, 15.3, -63.2 deg; the left arm mirrors it).
view_posture:
  left:
    joint_1_rad: 0.5288
    joint_2_rad: -1.3352
    joint_3_rad: 1.0455
    joint_4_rad: 0.3595
    joint_5_rad: 1.1065
    joint_6_rad: -0.267
    joint_7_rad: 1.103
  right:
    joint_1_rad: -0.5288
    joint_2_rad: -1.3352
    joint_3_rad: 1.0455
    joint_4_rad: -0.3595
    joint_5_rad: 1.1065
    joint_6_rad: 0.267
    joint_7_rad: -1.103
  # every joint point and the TCP at least this far outside the image (metres at its depth),
  # checked when the cell is loaded; it stands for the links' bulk [0..0.5]
  margin_m: 0.03

# The overhead camera (app/hardware/uvc_camera.py). Its size must be the calibration's.
camera_device:
  # a device index ("0"), a device path ("/dev/video0"), or a video file to replay
  device: "0"
  width_px: 1920
  height_px: 1080
  # MJPG gives a BRIO 30 fps up to 4K over USB 3
  fourcc: MJPG
  fps: 30
  # fixed exposure keeps the cables' brightness the same from step to step
  auto_exposure: false
  # the V4L2 exposure_time_absolute value (100 us units on a BRIO) [-20..100000]
  exposure: 156
  # frames dropped after opening, while white balance settles [0..300]
  warmup_frames: 30
  read_timeout_s: 2.0
  max_read_attempts: 5
