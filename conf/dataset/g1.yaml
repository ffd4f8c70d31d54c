# @package dataset
# Written by `python -m falldet.run +experiment=calibrate robot=g1` (copied from its run directory).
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
prepush_magnitude: [0.0, 42.0]
