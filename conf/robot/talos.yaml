# @package _global_
defaults:
  - override /dataset: talos  # its push ranges, conf/dataset/talos.yaml
# robot=talos: urdf/reduced/talos.urdf (93.34 kg). Written by `python -m falldet.run +experiment=reduce reduce.source=talos`
# (falldet/robots/reduce/robot_yaml.py); do not edit by hand: rerun it.
# q_ref 0: the URDF's q = 0 is its standing posture. kp, kd, d_com, k_foot, d_foot: biped4's tuned
# gains carried over by dynamic similarity (falldet/robots/gains.py: stiffness over m g l of what each
# joint carries, the damping ratio kept, the CoM and foot gains over M sqrt(g h) and M g L).
# torque_limit: the URDF's effort limits (both legs' pitch joints summed). com_x_ref: the standing CoM
# ahead of the ankle.
robot:
  name: talos
controller:
  q_ref: [0.0, 0.0, 0.0]
  kp: [819.843, 719.102, 564.154]
  kd: [28.5552, 23.4876, 16.5519]
  torque_limit: [320.0, 600.0, 320.0]
  com_x_ref: 0.00758746
  d_com: 407.068
  k_foot: 206.63
  d_foot: 19.311
