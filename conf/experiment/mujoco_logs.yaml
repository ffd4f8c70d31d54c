# @package _global_
# The data set's draws (dataset.*, variability.*: same faults, pre-pushes, robots and sensor noise per trajectory id)
# simulated in MuJoCo (pip install 'falldet[mujoco]'; mujoco.* settings, docs/mujoco.md) and written as a log folder,
# logs/ in the run directory: logs.parquet, outcomes.parquet, config.yaml, manifest.json, report.txt (docs/logs.md).
# Realistic sensing by default (the measured columns a robot would log); sensors=ideal logs only the true state.
defaults:
  - override /sensors: realistic
job: mujoco_logs
