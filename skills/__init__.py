"""Robot skills: Divergence Push, Cluster Dilation, pick and place (declutter), home, and the
arm choice. Each skill plans its whole motion sequence first (Pinocchio IK, ruckig
trajectories, every trajectory checked by the safety gate) and only then sends it, step by
step, through a gated backend (see :mod:`skills.sequence`)."""
