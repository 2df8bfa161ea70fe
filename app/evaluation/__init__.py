"""Evaluation: ground truth and the CONTRACTS.md §3 metric; the only code that reads truth."""
