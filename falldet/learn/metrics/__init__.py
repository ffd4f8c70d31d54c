"""Scoring declarations: per-trajectory outcomes and rates, the honest bounds (oracle and baselines) and the
time-to-fall metrics."""
