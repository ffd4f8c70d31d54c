# @package dataset
# Written by `python -m falldet.run +experiment=calibrate robot=g1` (copied from its run directory).
# Ranges from the medians of the thresholds (the rule before 2026-12-19). The mean rule of falldet/data/calibrate.py
# puts the fall fraction of these ranges at 0.500 abrupt, 0.503 incipient (from the thresholds below), so they stay.
# Measured thresholds (N): fault_type onset prepush -> lift fall
#   abrupt    2.50 s    0.0 ->    83.0   106.2
#   abrupt    2.50 s   42.0 ->    83.0   106.2
#   abrupt    3.00 s    0.0 ->    83.0   106.2
#   abrupt    3.00 s   42.0 ->    83.0   106.2
#   abrupt    3.50 s    0.0 ->    83.0   106.2
#   abrupt    3.50 s   42.0 ->    83.0   106.2
#   incipient 2.00 s    0.0 ->    10.1    11.6
#   incipient 2.00 s   42.0 ->    10.0    11.5
#   incipient 2.75 s    0.0 ->    10.1    11.6
#   incipient 2.75 s   42.0 ->    10.1    11.6
#   incipient 3.50 s    0.0 ->    10.1    11.6
#   incipient 3.50 s   42.0 ->    10.1    11.6
abrupt:
  magnitude: [59.7, 152.7]
incipient:
  magnitude: [8.52, 14.68]
# intermittent (added 2026-12-19 by the rule of falldet/data/calibrate.py from the abrupt range and the mean of
# the abrupt fall thresholds above, 106.20 N; nothing bisected again):
intermittent:
  magnitude: [59.7, 152.7]
  first_magnitude: [53.1, 90.3]
prepush_magnitude: [0.0, 42.0]
