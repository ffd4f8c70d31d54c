"""A robot's own standing-controller gains, by dynamic similarity with a tuned reference robot.

Two robots of the same shape but other sizes and masses stand and fall alike when every
gain keeps the same dimensionless value: a joint's stiffness measured against the gravity
toppling stiffness ``m g l`` of what the joint carries (mass ``m`` above it, its CoM at
distance ``l``), its damping against ``sqrt(kp I)`` (``I``: the carried inertia about the
joint, so the damping ratio is kept), the CoM-velocity gain against ``M sqrt(g h)`` and
the foot-flat gains against ``M g L`` (``L`` the foot length) and ``M g L sqrt(h / g)``.
:func:`similar_gains` applies that rule to a robot at its standing posture, given the
reference robot (biped4, hand-tuned) and its gains: the numbers are the new robot's,
computed from its own masses, lengths and inertias; only the dimensionless values carry over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from falldet.robots.model import Robot
from falldet.schema import FIRST_ACTUATED, JOINT_NAMES

__all__ = ["Gains", "JointLoad", "joint_loads", "similar_gains"]


@dataclass(frozen=True)
class JointLoad:
    """What one actuated joint carries at a posture: mass above it, its CoM's distance, inertia about the joint."""

    mass: float  # kg
    lever: float  # m: joint axis to the carried CoM, in the sagittal plane
    inertia: float  # kg m^2, about the joint's pitch axis

    def toppling_stiffness(self, gravity: float) -> float:
        """N m/rad: the gravity torque per radian of lean of what the joint carries, m g l."""
        return self.mass * gravity * self.lever


@dataclass(frozen=True)
class Gains:
    """The standing controller's robot-dependent gains (the ``controller.*`` keys of the same names)."""

    kp: tuple[float, float, float]
    kd: tuple[float, float, float]
    d_com: float
    k_foot: float
    d_foot: float


def joint_loads(robot: Robot, q: np.ndarray) -> list[JointLoad]:
    """Per actuated joint (ankle, knee, hip), what it carries at configuration ``q`` (Pinocchio's subtrees)."""
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q)
    loads = []
    for index in range(FIRST_ACTUATED + 1, FIRST_ACTUATED + 1 + len(JOINT_NAMES)):
        axis = data.oMi[index].translation
        carried = pin.Inertia.Zero()
        for body in model.subtrees[index]:  # the joint's body and every body below it in the tree
            carried += data.oMi[body].act(model.inertias[body])  # world frame: parallel-axis terms exact
        offset = carried.lever - axis
        lever = math.hypot(offset[0], offset[2])
        inertia = float(carried.inertia[1, 1]) + carried.mass * lever**2  # about the joint's pitch axis
        loads.append(JointLoad(float(carried.mass), lever, inertia))
    return loads


def _foot_length(robot: Robot) -> float:
    heel, toe = robot.foot_points()
    return float(toe[0] - heel[0])


def similar_gains(robot: Robot, q_stand: np.ndarray, reference: Robot, q_reference: np.ndarray,
                  reference_gains: Gains) -> Gains:
    """The gains that give ``robot`` (standing at ``q_stand``) the reference's dimensionless gains."""
    g = robot.gravity
    loads, ref_loads = joint_loads(robot, q_stand), joint_loads(reference, q_reference)
    kp, kd = [], []
    for load, ref, kp_ref, kd_ref in zip(loads, ref_loads, reference_gains.kp, reference_gains.kd, strict=True):
        stiffness = kp_ref * load.toppling_stiffness(g) / ref.toppling_stiffness(reference.gravity)
        kp.append(stiffness)
        kd.append(kd_ref * math.sqrt(stiffness * load.inertia / (kp_ref * ref.inertia)))
    mass, height, foot = robot.mass, float(robot.com(q_stand)[0][1]), _foot_length(robot)
    ref_mass, ref_height, ref_foot = reference.mass, float(reference.com(q_reference)[0][1]), _foot_length(reference)
    velocity_scale = mass * math.sqrt(g * height) / (ref_mass * math.sqrt(reference.gravity * ref_height))
    torque_scale = mass * g * foot / (ref_mass * reference.gravity * ref_foot)
    time_scale = math.sqrt(height / g) / math.sqrt(ref_height / reference.gravity)
    return Gains(kp=(kp[0], kp[1], kp[2]), kd=(kd[0], kd[1], kd[2]),
                 d_com=reference_gains.d_com * velocity_scale, k_foot=reference_gains.k_foot * torque_scale,
                 d_foot=reference_gains.d_foot * torque_scale * time_scale)
