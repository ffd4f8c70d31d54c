# @package dataset
# The whole Talos in MuJoCo (robot=talos_3d), pushed from every direction: `python -m falldet.run
# +experiment=calibrate3d humanoid3d.robot=talos` bisected its fall thresholds at every 45 degrees
# (docs/robots3d.md, 2026-12-24, soles the exact extent of the feet's collision meshes):
#   azimuth (deg)         0     45     90    135    180    225    270    315
#   abrupt fall (N)    247.6  342.8  259.3  354.5  316.4  348.6  254.9  344.2
#   incipient fall (N)  26.1   36.0   33.1   43.9   34.3   43.1   32.5   36.0
# Ranges as conf/dataset/g1_3d.yaml's: the planar calibration's ratios around the forward threshold, each
# direction's threshold over the forward one as its direction_scale.
direction: any
abrupt:
  magnitude: [131.2, 364.0]
  direction_scale: [1.0, 1.385, 1.047, 1.432, 1.278, 1.408, 1.029, 1.390]
incipient:
  magnitude: [17.3, 34.9]
  direction_scale: [1.0, 1.379, 1.268, 1.682, 1.314, 1.651, 1.245, 1.379]
intermittent:
  magnitude: [131.2, 364.0]
  first_magnitude: [131.2, 208.7]
  direction_scale: [1.0, 1.385, 1.047, 1.432, 1.278, 1.408, 1.029, 1.390]
prepush_magnitude: [0.0, 94.1]
