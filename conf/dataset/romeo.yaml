# @package dataset
# Written by `python -m falldet.run +experiment=calibrate robot=romeo` (copied from its run directory).
# Ranges from the means of the thresholds over the cases (falldet/data/calibrate.py).
# Measured thresholds (N): fault_type onset prepush -> lift fall
#   abrupt    2.50 s    0.0 ->   189.8   191.2
#   abrupt    2.50 s   96.1 ->   186.7   188.1
#   abrupt    3.00 s    0.0 ->   189.8   191.2
#   abrupt    3.00 s   96.1 ->   188.6   189.2
#   abrupt    3.50 s    0.0 ->   189.8   191.2
#   abrupt    3.50 s   96.1 ->   190.1   191.3
#   incipient 2.00 s    0.0 ->    19.6    19.8
#   incipient 2.00 s   96.1 ->    19.3    19.4
#   incipient 2.75 s    0.0 ->    19.6    19.8
#   incipient 2.75 s   96.1 ->    19.6    19.7
#   incipient 3.50 s    0.0 ->    19.6    19.8
#   incipient 3.50 s   96.1 ->    19.7    19.8
abrupt:
  magnitude: [187.89, 192.85]
incipient:
  magnitude: [19.427, 19.972]
intermittent:
  magnitude: [187.89, 192.85]
  first_magnitude: [95.18, 161.81]
  t_final: 11.0
# Romeo's falls are slow (onset to fall up to 4.5 s): at biped4's 8 s horizon one safe-labelled trajectory of 400
# was still falling (foot pitched 0.62 rad at 7.98 s), so its horizon is 2 s longer (`dataset.t_final=10` when this
# file was written; intermittent 11 s).
t_final: 10.0  # s, the horizon the outcomes above were judged over
prepush_magnitude: [0.0, 96.1]
