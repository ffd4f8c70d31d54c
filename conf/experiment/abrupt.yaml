# @package _global_
# Train and test the detectors on the abrupt-fault trajectories (0.075 s pushes), paper Tables I-II "abrupt".
job: abrupt
fault_types: [abrupt]
