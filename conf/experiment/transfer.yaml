# @package _global_
# Detectors trained on one robot's data set and tested on another's, with the features as they are and
# dimensionless (falldet/experiments/transfer.py): transfer.train_robot=NAME transfer.test_robot=NAME, each a
# robot of conf/robot/ with calibrated push ranges (conf/dataset/NAME.yaml; biped4's are the default ranges).
job: transfer
fault_types: [abrupt, incipient]
