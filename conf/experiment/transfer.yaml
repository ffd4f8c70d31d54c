# @package _global_
# Detectors trained on one robot's data set and tested on another's, with the features as they are and
# dimensionless (falldet/experiments/runs/transfer.py): transfer.train_robots=[A,...] transfer.test_robots=[B,...]
# (every pair of distinct robots), each a robot of conf/robot/ with calibrated push ranges (conf/dataset/NAME.yaml;
# biped4's are the default ranges).
job: transfer
fault_types: [abrupt, incipient]
