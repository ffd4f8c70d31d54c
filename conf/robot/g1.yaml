# @package _global_
defaults:
  - override /dataset: g1  # its push ranges, conf/dataset/g1.yaml
# robot=g1: urdf/reduced/g1.urdf (33.34 kg). Written by `python -m falldet.run +experiment=reduce reduce.source=g1`
# (falldet/robots/reduce/robot_yaml.py); do not edit by hand: rerun it.
# q_ref 0: the URDF's q = 0 is its standing posture. kp, kd, d_com, k_foot, d_foot: biped4's tuned
# gains carried over by dynamic similarity (falldet/robots/gains.py: stiffness over m g l of what each
# joint carries, the damping ratio kept, the CoM and foot gains over M sqrt(g h) and M g L).
# torque_limit: the URDF's effort limits (both legs' pitch joints summed). com_x_ref: the standing CoM
# ahead of the ankle.
robot:
  name: g1
controller:
  q_ref: [0.0, 0.0, 0.0]
  kp: [241.657, 182.066, 115.141]
  kd: [7.6313, 5.20657, 2.84759]
  torque_limit: [70.0, 278.0, 176.0]
  com_x_ref: 0.0506992
  d_com: 128.604
  k_foot: 60.1645
  d_foot: 4.97287
