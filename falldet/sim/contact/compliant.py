"""The compliant ground: the paper's spring-damper contact at heel and toe with regularised friction.

:class:`CompliantContact` gives the ground reactions from the heel and toe kinematics of
:class:`~falldet.sim.contact.foot.FootDynamics`; the plant adds them to the generalized force of Pinocchio's ABA
and declares itself stiff, so the simulator's ``auto`` method integrates it with ros34pw2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from falldet.errors import SimulationError
from falldet.schema import ContactMode
from falldet.sim.contact.foot import FOOT_PITCH, HEEL, TOE, FootDynamics

__all__ = ["CompliantContact"]


@dataclass
class CompliantContact:
    """Spring-damper ground at heel and toe, as the paper's MATLAB model.

    Normal: f_z = max(0, k d - c dz/dt) for a penetration d = -z > 0. Tangential: a
    spring-damper to an anchor point (two extra states) capped at mu f_z; while the
    cap is active the anchor slides along, so the tangential force is Coulomb-like
    (regularised friction). The anchor resets to the point at touchdown.
    """

    stiffness: float = 2.0e5  # N/m, per point
    damping: float = 5.0e2  # N s/m
    tangential_stiffness: float = 2.0e5
    tangential_damping: float = 5.0e2
    friction: float = 0.8

    num_states = 2  # tangential anchor x of heel and toe

    def forces(self, fd: FootDynamics, anchors: np.ndarray, forces: np.ndarray, anchor_rate: np.ndarray) -> None:
        """Ground reactions (f_heel_x, f_heel_z, f_toe_x, f_toe_z) and the anchors' rates."""
        pos, vel = fd.pos.tolist(), fd.vel.tolist()
        for point in (HEEL, TOE):
            depth = -pos[2 * point + 1]
            dx = vel[2 * point]
            fz = max(0.0, self.stiffness * depth - self.damping * vel[2 * point + 1]) if depth > 0.0 else 0.0
            trial = -self.tangential_stiffness * (pos[2 * point] - anchors[point]) - self.tangential_damping * dx
            limit = self.friction * fz
            if trial > limit:
                forces[2 * point], anchor_rate[point] = limit, dx
            elif trial < -limit:
                forces[2 * point], anchor_rate[point] = -limit, dx
            else:
                forces[2 * point], anchor_rate[point] = trial, 0.0
            forces[2 * point + 1] = fz

    def rest_configuration(self, fd: FootDynamics, q: np.ndarray) -> np.ndarray:
        """``q`` with the foot sunk into the springs so that they carry the robot's weight at rest (a new array).

        The loads are the lever rule's: the heel and toe share the weight in inverse proportion to
        their horizontal distances from the centre of mass, so both the vertical forces and their
        moment balance gravity (the tangential springs start unstretched, the joints where ``q`` puts
        them). Each point sinks by its load over the stiffness; base height and foot pitch follow by
        Newton's method on the two heights (the CoM moves with the pitch, so the loads are updated too).
        """
        robot = fd.robot
        weight = robot.mass * robot.gravity
        q = np.array(q, dtype=float)
        v = np.zeros(fd.nv)
        for _ in range(20):
            fd.update(q, v, inertia=False)
            com_x = float(pin.centerOfMass(fd.model, fd.data, q)[0])
            heel_x, toe_x = fd.pos[0], fd.pos[2]
            toe_share = (com_x - heel_x) / (toe_x - heel_x)
            if not 0.0 < toe_share < 1.0:
                raise SimulationError(f"the centre of mass (x = {com_x:.4g} m) is not over the foot "
                                      f"(heel {heel_x:.4g} m, toe {toe_x:.4g} m): no rest on the ground springs")
            target = -weight * np.array([1.0 - toe_share, toe_share]) / self.stiffness  # the heights of heel, toe
            residual = fd.pos[1::2] - target
            if np.max(np.abs(residual)) < 1e-13:
                return q
            jac = fd.Jc[1::2][:, [1, FOOT_PITCH]]  # d(heel z, toe z)/d(base z, foot pitch)
            q[[1, FOOT_PITCH]] -= np.linalg.solve(jac, residual)
        raise SimulationError("the rest configuration on the ground springs did not converge")

    def spring_energy(self, fd: FootDynamics, anchors: np.ndarray) -> float:
        """Energy stored in the ground springs (J), for energy checks."""
        energy = 0.0
        for point in (HEEL, TOE):
            depth = -fd.pos[2 * point + 1]
            if depth > 0:
                energy += 0.5 * self.stiffness * depth**2
                energy += 0.5 * self.tangential_stiffness * (fd.pos[2 * point] - anchors[point]) ** 2
        return energy

    @staticmethod
    def mode_of(forces: np.ndarray) -> ContactMode:
        return ContactMode.of_contacts(bool(forces[1] > 0.0), bool(forces[3] > 0.0))
