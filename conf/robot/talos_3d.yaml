# @package _global_
# robot=talos_3d: the whole talos of example-robot-data in MuJoCo (robot.model=whole, docs/robots3d.md), pushed from
# every direction. Its planar reduction's file (robot=talos) gives the standing controller's leg gains and the
# robot's scales; the 3D features replace the planar ones.
defaults:
  - talos
  - override /dataset: talos_3d
  - override /ros: talos_3d
  - _self_
robot:
  model: whole
# the detectors whose inputs a whole robot has (edge_time and cop_edge read the planar support features); the CNN
# reads its raw signals (80-114 channels), trained with JAX (the nn extra: pip install -e '.[nn]')
detectors: [svm, ward, threshold, capture_point, cnn]
cnn:
  backend: jax
features:
  names: [L_cop_minus_L_com_x, L_cop_minus_L_com_y, com_to_edge, vcom_x, vcom_y, xcom_past_edge, trunk_roll,
          trunk_pitch, v_trunk_roll, v_trunk_pitch]
