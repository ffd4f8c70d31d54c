# @package dataset
# Written by `python -m falldet.run +experiment=calibrate robot=talos` (copied from its run directory).
# Ranges from the medians of the thresholds (the rule before 2026-12-19). The mean rule of falldet/data/calibrate.py
# puts the fall fraction of these ranges at 0.500 abrupt, 0.496 incipient (from the thresholds below), so they stay.
# Measured thresholds (N): fault_type onset prepush -> lift fall
#   abrupt    2.50 s    0.0 ->   297.5   380.9
#   abrupt    2.50 s  148.8 ->   296.7   376.0
#   abrupt    3.00 s    0.0 ->   297.5   380.9
#   abrupt    3.00 s  148.8 ->   293.7   376.0
#   abrupt    3.50 s    0.0 ->   297.5   380.9
#   abrupt    3.50 s  148.8 ->   296.7   376.0
#   incipient 2.00 s    0.0 ->    32.4    38.1
#   incipient 2.00 s  148.8 ->    32.1    38.1
#   incipient 2.75 s    0.0 ->    32.4    38.1
#   incipient 2.75 s  148.8 ->    32.4    38.1
#   incipient 3.50 s    0.0 ->    32.4    38.1
#   incipient 3.50 s  148.8 ->    32.5    38.6
abrupt:
  magnitude: [215.8, 541.0]
incipient:
  magnitude: [26.8, 49.4]
# intermittent (added 2026-12-19 by the rule of falldet/data/calibrate.py from the abrupt range and the mean of
# the abrupt fall thresholds above, 378.45 N; nothing bisected again):
intermittent:
  magnitude: [215.8, 541.0]
  first_magnitude: [189.2, 321.7]
prepush_magnitude: [0.0, 148.8]
