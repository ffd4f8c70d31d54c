# @package _global_
# Train and test the detectors on the incipient-fault trajectories (1 s pushes), paper Tables I-II "incipient".
job: incipient
fault_types: [incipient]
