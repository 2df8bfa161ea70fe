"""The robot model and its motions: config, kinematics, trajectories and the safety gate."""
