"""The application layer: ``app/`` (config schema, job table, registry, sweep, artifacts), ``runs/`` (what the jobs
run) and ``reports/`` (the run's tables and plots). May import every layer below it.
"""
