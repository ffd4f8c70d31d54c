# @package _global_
# One push of a whole 3D humanoid in MuJoCo (docs/robots3d.md): humanoid3d.robot=g1|talos, humanoid3d.kind=abrupt|
# incipient, humanoid3d.magnitude (N), humanoid3d.direction (degrees: 0 forward, 90 to the robot's left).
job: push3d
