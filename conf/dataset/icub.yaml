# @package dataset
# Written by `python -m falldet.run +experiment=calibrate robot=icub` (copied from its run directory).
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
prepush_magnitude: [0.0, 29.8]
