# @package _global_
# Multi-class detection (paper Section IV, Tables IV-V): a fault-type identifier switching between an
# abrupt- and an incipient-fault detector (multiclass-svm, multiclass-ward), beside the binary svm and ward
# trained on both fault types, on the same folds.
job: multiclass
fault_types: [abrupt, incipient]
