"""Perception: from one RGB image to traced cables. Uses the image only, never simulator state."""
