"""Robot skills on Pinocchio IK and ruckig trajectories (the simulated cell is a later issue)."""
