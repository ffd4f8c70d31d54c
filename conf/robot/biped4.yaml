# @package _global_
# robot=biped4 (default): the hand-made four-link biped of urdf/biped4.urdf (Winter's tables, 75 kg, 1.75 m).
# Its controller gains are the tuned defaults of falldet/sim/scenario.py ControllerConfig; the other robots'
# gains are derived from these by dynamic similarity (falldet/robots/gains.py).
robot:
  name: biped4
