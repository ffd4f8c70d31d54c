# @package dataset
# Written by `python -m falldet.run +experiment=calibrate`.
# Ranges from the medians of the thresholds (the rule before 2026-12-19). The mean rule of falldet/data/calibrate.py
# puts the fall fraction of these ranges at 0.503 abrupt, 0.505 incipient (from the thresholds below), so they stay.
# Measured thresholds (N): fault_type onset prepush -> lift fall
#   abrupt    2.50 s    0.0 ->   467.3   610.4
#   abrupt    2.50 s  233.7 ->   467.3   610.4
#   abrupt    3.00 s    0.0 ->   467.3   610.4
#   abrupt    3.00 s  233.7 ->   534.5   605.5
#   abrupt    3.50 s    0.0 ->   467.3   610.4
#   abrupt    3.50 s  233.7 ->   468.3   605.5
#   incipient 2.00 s    0.0 ->    50.5    61.0
#   incipient 2.00 s  233.7 ->    50.1    60.5
#   incipient 2.75 s    0.0 ->    50.5    61.0
#   incipient 2.75 s  233.7 ->    50.1    60.5
#   incipient 3.50 s    0.0 ->    50.5    61.0
#   incipient 3.50 s  233.7 ->    50.5    61.0
abrupt:
  magnitude: [324.2, 896.5]
incipient:
  magnitude: [40.1, 82.0]
prepush_magnitude: [0.0, 233.7]
