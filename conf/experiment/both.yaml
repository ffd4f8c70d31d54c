# @package _global_
# Train and test the detectors on abrupt and incipient trajectories together, paper Tables I-II "both".
job: both
fault_types: [abrupt, incipient]
