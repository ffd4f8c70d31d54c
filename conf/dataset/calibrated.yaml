# @package dataset
# Provisional ranges from single bisections at onset 0.3 s without pre-push (abrupt: lift 467 N,
# fall 571 N; incipient: lift 50 N, fall 61 N). `+experiment=calibrate` rewrites this file.
abrupt:
  magnitude: [360.0, 780.0]
incipient:
  magnitude: [40.0, 82.0]
prepush_magnitude: [0.0, 150.0]
