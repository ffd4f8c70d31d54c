# @package dataset
# Written by `python -m falldet.run +experiment=calibrate robot=romeo` (copied from its run directory).
# Measured thresholds (N): fault_type onset prepush -> lift fall
#   abrupt    2.50 s    0.0 ->   192.3   195.3
#   abrupt    2.50 s   96.1 ->   187.5   190.4
#   abrupt    3.00 s    0.0 ->   192.3   195.3
#   abrupt    3.00 s   96.1 ->   190.4   190.4
#   abrupt    3.50 s    0.0 ->   192.3   195.3
#   abrupt    3.50 s   96.1 ->   192.3   195.3
#   incipient 2.00 s    0.0 ->    19.7    20.0
#   incipient 2.00 s   96.1 ->    19.5    19.5
#   incipient 2.75 s    0.0 ->    19.7    20.0
#   incipient 2.75 s   96.1 ->    19.7    20.0
#   incipient 3.50 s    0.0 ->    19.7    20.0
#   incipient 3.50 s   96.1 ->    19.7    20.0
abrupt:
  magnitude: [189.2, 201.4]
incipient:
  magnitude: [19.4, 20.6]
prepush_magnitude: [0.0, 96.1]
