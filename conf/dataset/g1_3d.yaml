# @package dataset
# The whole G1 in MuJoCo (robot=g1_3d), pushed from every direction: `python -m falldet.run +experiment=calibrate3d
# humanoid3d.robot=g1` bisected its fall thresholds at every 45 degrees (docs/robots3d.md, 2026-12-24):
#   azimuth (deg)        0     45     90    135    180    225    270    315
#   abrupt fall (N)    70.3   92.3  117.2  114.3   99.6  114.3  121.6   92.3
#   incipient fall (N)  8.2   11.1   17.3   15.8   12.0   15.8   17.6   11.1
# The ranges are the planar calibration's around the forward threshold (abrupt [0.53, 1.47] x 70.3 N, incipient
# [0.66, 1.34] x 8.2 N, pre-push up to 0.38 x 70.3 N, conf/dataset/calibrated.yaml's ratios); direction_scale is
# each direction's threshold over the forward one, so that about half of each direction's pushes fall.
direction: any
abrupt:
  magnitude: [37.3, 103.3]
  direction_scale: [1.0, 1.313, 1.667, 1.626, 1.417, 1.626, 1.730, 1.313]
incipient:
  magnitude: [5.41, 10.99]
  direction_scale: [1.0, 1.354, 2.110, 1.927, 1.463, 1.927, 2.146, 1.354]
intermittent:
  magnitude: [37.3, 103.3]
  first_magnitude: [37.3, 59.3]
  direction_scale: [1.0, 1.313, 1.667, 1.626, 1.417, 1.626, 1.730, 1.313]
prepush_magnitude: [0.0, 26.7]
