# @package _global_
# Reduce a 3D humanoid of example-robot-data (reduce.source=talos|g1|icub|romeo) to the planar four-link biped:
# writes urdf/reduced/<source>.urdf (reduce.output=DIR: DIR/<source>.urdf) and prints its mass, CoM height and
# foot length. The method and the sources of its numbers: falldet/robots/reduce/reduction.py and the URDF's header.
job: reduce
