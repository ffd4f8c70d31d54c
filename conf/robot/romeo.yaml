# @package _global_
defaults:
  - override /dataset: romeo  # its push ranges, conf/dataset/romeo.yaml
# robot=romeo: urdf/reduced/romeo.urdf (40.53 kg). Written by `python -m falldet.run +experiment=reduce reduce.source=romeo`
# (falldet/robots/reduce/robot_yaml.py); do not edit by hand: rerun it.
# q_ref 0: the URDF's q = 0 is its standing posture. kp, kd, d_com, k_foot, d_foot: biped4's tuned
# gains carried over by dynamic similarity (falldet/robots/gains.py: stiffness over m g l of what each
# joint carries, the damping ratio kept, the CoM and foot gains over M sqrt(g h) and M g L).
# torque_limit: the URDF's effort limits (both legs' pitch joints summed). com_x_ref: the standing CoM
# ahead of the ankle.
robot:
  name: romeo
controller:
  q_ref: [0.0, 0.0, 0.0]
  kp: [276.705, 220.969, 167.998]
  kd: [8.95623, 6.76571, 4.95009]
  torque_limit: [51.52, 76.34, 93.2]
  com_x_ref: 0.0324014
  d_com: 153.776
  k_foot: 99.2711
  d_foot: 8.07114
