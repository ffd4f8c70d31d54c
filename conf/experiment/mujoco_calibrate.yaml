# @package _global_
# The lift and fall thresholds of abrupt and incipient pushes in MuJoCo (falldet[mujoco], mujoco.* settings), bisected
# as +experiment=calibrate does in falldet (falldet/data/calibrate.py with MuJoCo's simulator); calibrated.yaml in
# the run directory holds every measurement (docs/mujoco.md compares them with falldet's).
job: mujoco_calibrate
