# @package dataset
# Written by `python -m falldet.run +experiment=calibrate robot=icub` (copied from its run directory).
# Ranges from the medians of the thresholds (the rule before 2026-12-19). The mean rule of falldet/data/calibrate.py
# puts the fall fraction of these ranges at 0.501 abrupt, 0.502 incipient (from the thresholds below), so they stay.
# Measured thresholds (N): fault_type onset prepush -> lift fall
#   abrupt    2.50 s    0.0 ->    58.4    73.2
#   abrupt    2.50 s   29.8 ->    58.4    73.2
#   abrupt    3.00 s    0.0 ->    58.4    73.2
#   abrupt    3.00 s   29.8 ->    58.4    73.2
#   abrupt    3.50 s    0.0 ->    58.4    73.2
#   abrupt    3.50 s   29.8 ->    58.4    73.2
#   incipient 2.00 s    0.0 ->     8.0     8.8
#   incipient 2.00 s   29.8 ->     7.9     8.7
#   incipient 2.75 s    0.0 ->     8.0     8.8
#   incipient 2.75 s   29.8 ->     8.0     8.8
#   incipient 3.50 s    0.0 ->     8.0     8.8
#   incipient 3.50 s   29.8 ->     8.0     8.8
abrupt:
  magnitude: [43.5, 103.0]
incipient:
  magnitude: [7.14, 10.44]
# intermittent (added 2026-12-19 by the rule of falldet/data/calibrate.py from the abrupt range and the mean of
# the abrupt fall thresholds above, 73.20 N; nothing bisected again):
intermittent:
  magnitude: [43.5, 103.0]
  first_magnitude: [36.6, 62.2]
prepush_magnitude: [0.0, 29.8]
