# @package _global_
# Bisect the lift and fall thresholds of each fault type and write conf/dataset/calibrated.yaml.
job: calibrate
