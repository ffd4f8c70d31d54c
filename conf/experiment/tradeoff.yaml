# @package _global_
# Lead time against false alarms: the detectors at eval.max_fpr in tradeoff.max_fpr (abrupt trajectories;
# fault_types=[abrupt,incipient] for both).
job: tradeoff
fault_types: [abrupt]
