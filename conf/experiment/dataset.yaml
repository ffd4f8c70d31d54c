# @package _global_
# Generate (or reuse from the cache under dataset.root) the abrupt + incipient data set.
job: dataset
