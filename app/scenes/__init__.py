"""Scenes: synthetic test images with ground truth (not the simulator)."""
