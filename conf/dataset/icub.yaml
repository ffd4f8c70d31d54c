# @package dataset
# Written by `python -m falldet.run +experiment=calibrate robot=icub` (copied from its run directory).
# Measured thresholds (N): fault_type onset prepush -> lift fall
#   abrupt    2.50 s    0.0 ->    59.5    73.2
#   abrupt    2.50 s   29.8 ->    59.5    73.2
#   abrupt    3.00 s    0.0 ->    59.5    73.2
#   abrupt    3.00 s   29.8 ->    59.5    73.2
#   abrupt    3.50 s    0.0 ->    59.5    73.2
#   abrupt    3.50 s   29.8 ->    59.5    73.2
#   incipient 2.00 s    0.0 ->     8.0     8.8
#   incipient 2.00 s   29.8 ->     8.0     8.8
#   incipient 2.75 s    0.0 ->     8.0     8.8
#   incipient 2.75 s   29.8 ->     8.0     8.8
#   incipient 3.50 s    0.0 ->     8.0     8.8
#   incipient 3.50 s   29.8 ->     8.0     8.8
abrupt:
  magnitude: [45.8, 100.7]
incipient:
  magnitude: [7.1, 10.4]
prepush_magnitude: [0.0, 29.8]
