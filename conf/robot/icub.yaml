# @package _global_
defaults:
  - override /dataset: icub  # its push ranges, conf/dataset/icub.yaml
# robot=icub: urdf/reduced/icub.urdf (28.35 kg). Written by `python -m falldet.run +experiment=reduce reduce.source=icub`
# (falldet/robots/reduce/robot_yaml.py); do not edit by hand: rerun it.
# q_ref 0: the URDF's q = 0 is its standing posture. kp, kd, d_com, k_foot, d_foot: biped4's tuned
# gains carried over by dynamic similarity (falldet/robots/gains.py: stiffness over m g l of what each
# joint carries, the damping ratio kept, the CoM and foot gains over M sqrt(g h) and M g L).
# torque_limit: the URDF's effort limits (both legs' pitch joints summed). com_x_ref: the standing CoM
# ahead of the ankle.
robot:
  name: icub
controller:
  q_ref: [0.0, 0.0, 0.0]
  kp: [139.231, 106.759, 76.383]
  kd: [3.75502, 2.60516, 1.64684]
  torque_limit: [48.0, 60.0, 168.0]
  com_x_ref: 0.00797681
  d_com: 90.559
  k_foot: 44.4604
  d_foot: 3.04364
