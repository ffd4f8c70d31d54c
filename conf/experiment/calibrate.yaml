# @package _global_
# Bisect the lift and fall thresholds of each fault type; write the proposed ranges to calibrated.yaml in the
# run directory and print the overrides that use them (conf/dataset/calibrated.yaml is left alone).
job: calibrate
