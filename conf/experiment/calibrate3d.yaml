# @package _global_
# The fall thresholds of a whole 3D humanoid in MuJoCo by push direction (humanoid3d.azimuths), both push kinds,
# by bisection (docs/robots3d.md): thresholds.csv in the run directory.
job: calibrate3d
