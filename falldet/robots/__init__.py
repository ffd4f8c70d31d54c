"""The robots layer: a planar robot from its URDF (Pinocchio model, frames, CoM, momenta, CoP), the URDF
contract it must meet, the packaged robots and their configs, the gains carried between robots by dynamic
similarity, and ``reduce/`` (3D humanoid -> planar URDF). Imports only the base (errors, checks, schema).
"""
