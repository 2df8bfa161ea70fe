"""Outputs a user reads: traces.json (CONTRACTS.md §1) and the overlay picture."""
