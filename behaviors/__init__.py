"""py_trees behaviours, one per pipeline stage (the closed-loop tree is a later issue)."""
