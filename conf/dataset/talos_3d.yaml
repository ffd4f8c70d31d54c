# @package dataset
# The whole Talos in MuJoCo (robot=talos_3d), pushed from every direction: `python -m falldet.run
# +experiment=calibrate3d humanoid3d.robot=talos` bisected its fall thresholds at every 45 degrees
# (docs/robots3d.md, 2026-12-24):
#   azimuth (deg)         0     45     90    135    180    225    270    315
#   abrupt fall (N)    303.2  370.6  262.2  364.7  372.1  358.9  257.8  364.7
#   incipient fall (N)  32.2   44.2   33.7   45.7   40.7   44.8   32.8   44.2
# Ranges as conf/dataset/g1_3d.yaml's: the planar calibration's ratios around the forward threshold, each
# direction's threshold over the forward one as its direction_scale.
direction: any
abrupt:
  magnitude: [160.7, 445.7]
  direction_scale: [1.0, 1.222, 0.865, 1.203, 1.227, 1.184, 0.850, 1.203]
incipient:
  magnitude: [21.3, 43.1]
  direction_scale: [1.0, 1.373, 1.047, 1.419, 1.264, 1.391, 1.019, 1.373]
intermittent:
  magnitude: [160.7, 445.7]
  first_magnitude: [160.7, 255.6]
  direction_scale: [1.0, 1.222, 0.865, 1.203, 1.227, 1.184, 0.850, 1.203]
prepush_magnitude: [0.0, 115.2]
