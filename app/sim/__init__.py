"""The simulated cell: cell and camera config, pybullet world, rendering, ground truth."""
