"""Foot-ground contact of the planar plant: the foot's kinematics and dynamics terms, the rigid hybrid
contact (modes, impacts, Coulomb friction, the Painleve check) and the compliant spring-damper ground.
"""
