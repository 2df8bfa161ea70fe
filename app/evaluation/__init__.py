"""Evaluation: ground truth and the CONTRACTS.md §3 metric. The only code that reads ground truth."""
