# @package dataset
# Written by `python -m falldet.run +experiment=calibrate`.
# Measured thresholds (N): fault_type onset prepush -> lift fall
#   abrupt    2.50 s    0.0 ->   469.1   566.4
#   abrupt    2.50 s  234.5 ->   469.1   566.4
#   abrupt    3.00 s    0.0 ->   469.1   566.4
#   abrupt    3.00 s  234.5 ->   463.6   605.5
#   abrupt    3.50 s    0.0 ->   469.1   566.4
#   abrupt    3.50 s  234.5 ->   468.3   605.5
#   incipient 2.00 s    0.0 ->    50.1    60.5
#   incipient 2.00 s  234.5 ->    50.1    60.5
#   incipient 2.75 s    0.0 ->    50.2    63.0
#   incipient 2.75 s  234.5 ->    50.1    60.5
#   incipient 3.50 s    0.0 ->    50.1    60.5
#   incipient 3.50 s  234.5 ->    50.5    61.0
abrupt:
  magnitude: [371.7, 761.1]
incipient:
  magnitude: [39.7, 81.4]
prepush_magnitude: [0.0, 234.5]
