"""The sagittal reduction of a 3D humanoid of example-robot-data to falldet's planar four-link robot: the
humanoids' specs, the reduction at a standing posture, and the writers of its URDF and its robot config file.
"""
