"""The foot's Pinocchio terms: what both contact models need at one (q, v).

:class:`FootDynamics` evaluates the terms of eq. (1)-(2): the joint-space inertia D
(Pinocchio's CRBA; its inverse by the ABA-based ``computeMinverse`` for impacts), the bias
C qd + G (``nonLinearEffects``), the push point's Jacobian (a Pinocchio frame query), and the
heel and toe positions, velocities, Jacobian rows and drift Jdot qd in closed form on the foot
(checked against Pinocchio's frames at construction). The ground is the plane z = 0; the rigid
contact is :mod:`falldet.sim.contact.rigid`, the compliant ground :mod:`falldet.sim.contact.compliant`.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from falldet.errors import URDFError
from falldet.robots.model import LWA, Robot, foot_to_world
from falldet.schema import CONTACT_FORCE_COLUMNS, FIRST_ACTUATED

__all__ = ["FOOT_PITCH", "HEEL", "TOE", "FootDynamics"]

HEEL, TOE = 0, 1  # indices of the two contact points
FOOT_PITCH = FIRST_ACTUATED - 1  # q index of the foot's pitch, the planar base's rotation


class FootDynamics:
    """Pinocchio terms for one (q, v), recomputed in place by :meth:`update`.

    It owns a Pinocchio ``Data`` and the work arrays of the rigid solve, so it is
    per-context scratch (a plant context's), never shared. Contact quantities are
    stacked by row: heel x, heel z, toe x, toe z.

    Why the heel and toe terms are not Pinocchio frame queries: both points are fixed on
    the foot, the body of the planar floating base (x, z, pitch), so their positions,
    velocities, Jacobian rows and drift ``Jdot v`` are a rotation of two constant offsets,
    a few float operations; the six frame queries and their array copies cost more than
    the rest of the evaluation's Pinocchio calls (benchmarks/, docs/performance.md).
    The constructor checks the closed form against Pinocchio's frames at a test state
    (:class:`~falldet.errors.URDFError` if the points are not on the foot). The push
    point's Jacobian, on the torso, is a Pinocchio query, made only while a push acts.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model, self.data = robot.model, robot.model.createData()
        self.point_ids = (robot.frame_ids["heel"], robot.frame_ids["toe"])
        self.push_id = robot.frame_ids["push"]
        nv = self.model.nv
        rows = len(CONTACT_FORCE_COLUMNS)
        self.nv = nv
        self.q = np.zeros(nv)
        self.M = np.zeros((nv, nv))
        self.nle = np.zeros(nv)
        # d(heel x, heel z, toe x, toe z)/dq: only the pitch column (FOOT_PITCH) depends on q
        self.Jc = np.zeros((rows, nv))
        self.Jc[0::2, 0] = 1.0
        self.Jc[1::2, 1] = 1.0
        self.drift = np.zeros(rows)  # Jdot v of the same rows
        self.pos = np.zeros(rows)
        self.vel = np.zeros(rows)
        self.J_push = np.zeros((2, nv))
        self._push_q: bytes = b""  # the q at which J_push was computed
        self._force = np.zeros(nv)  # B u + J_push^T f_ext
        self._offsets = self._foot_offsets()
        # the rigid solve's KKT system [[M, -W^T], [G, 0]] and right-hand side, one per number of rows
        self.kkt = [np.zeros((nv + k, nv + k)) for k in range(rows + 1)]
        self.kkt_rhs = [np.zeros(nv + k) for k in range(rows + 1)]

    def _foot_offsets(self) -> tuple[float, float, float, float]:
        """Heel and toe (x, z) relative to the foot's origin at zero pitch, checked against Pinocchio's frames."""
        model, data = self.model, self.data
        zero = np.zeros(model.nq)
        pin.framesForwardKinematics(model, data, zero)
        origin = data.oMi[FOOT_PITCH + 1].translation
        offsets = []
        for fid in self.point_ids:
            p = data.oMf[fid].translation - origin
            offsets += [float(p[0]), float(p[2])]
        self._offsets = tuple(offsets)
        rng = np.random.default_rng(0)  # a fixed test state, not a random draw of the simulation
        q, v = rng.uniform(-0.5, 0.5, model.nq), rng.uniform(-1.0, 1.0, model.nv)
        self.update(q, v)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.computeJointJacobians(model, data, q)
        for point, fid in enumerate(self.point_ids):
            rows = slice(2 * point, 2 * point + 2)
            expected = (pin.updateFramePlacement(model, data, fid).translation[0:3:2],
                        pin.getFrameJacobian(model, data, fid, LWA)[0:3:2],
                        pin.getFrameClassicalAcceleration(model, data, fid, LWA).linear[0:3:2])
            if not all(np.allclose(a, b, atol=1e-12) for a, b in zip(
                    expected, (self.pos[rows], self.Jc[rows], self.drift[rows]), strict=True)):
                raise URDFError(f"contact frame '{model.frames[fid].name}' is not fixed on the foot "
                                f"(joint '{model.names[FOOT_PITCH + 1]}'): the contact kinematics assume it is")
        return self._offsets

    def update(self, q: np.ndarray, v: np.ndarray, inertia: bool = True) -> None:
        """The heel and toe kinematics at (q, v), and D (CRBA) and C qd + G (RNEA) unless ``inertia`` is False
        (the compliant solve needs neither: it calls :meth:`forward_dynamics`)."""
        if inertia:
            self.M = pin.crba(self.model, self.data, q)
            self.nle = pin.nonLinearEffects(self.model, self.data, q, v)
        self.q[:] = q
        x, z, pitch = q[0], q[1], q[FOOT_PITCH]
        vx, vz, rate = v[0], v[1], v[FOOT_PITCH]
        c, s = math.cos(pitch), math.sin(pitch)
        hx, hz, tx, tz = self._offsets
        # the offsets in the world; d/dpitch of a rotated offset (x', z') is (z', -x')
        hx, hz = foot_to_world(hx, hz, c, s)
        tx, tz = foot_to_world(tx, tz, c, s)
        Jc = self.Jc
        Jc[0, FOOT_PITCH], Jc[1, FOOT_PITCH], Jc[2, FOOT_PITCH], Jc[3, FOOT_PITCH] = hz, -hx, tz, -tx
        self.pos[:] = (x + hx, z + hz, x + tx, z + tz)
        self.vel[:] = (vx + hz * rate, vz - hx * rate, vx + tz * rate, vz - tx * rate)
        r2 = -rate * rate
        self.drift[:] = (r2 * hx, r2 * hz, r2 * tx, r2 * tz)

    def minv(self) -> np.ndarray:
        """D(q)^-1 (Pinocchio's ABA-based computeMinverse), for impacts."""
        return pin.computeMinverse(self.model, self.data, self.q)

    def applied_force(self, tau: np.ndarray, f_ext: np.ndarray) -> np.ndarray:
        """Generalized force of the torques and the push, B u + J_push^T f_ext (a work array)."""
        b = self._force
        fx, fz = f_ext.tolist()
        if fx or fz:
            key = self.q.tobytes()
            if key != self._push_q:
                J = pin.computeFrameJacobian(self.model, self.data, self.q, self.push_id, LWA)
                self.J_push[0] = J[0]
                self.J_push[1] = J[2]
                self._push_q = key
            np.dot(f_ext, self.J_push, out=b)
        else:
            b[:] = 0.0
        b[FIRST_ACTUATED:] += tau  # the actuated joints are the last coordinates
        return b

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, force: np.ndarray) -> np.ndarray:
        """qdd for the generalized force ``force`` (besides C qd + G): Pinocchio's ABA, O(n), no D formed."""
        return pin.aba(self.model, self.data, q, v, force)

    def free_force(self, tau: np.ndarray, f_ext: np.ndarray) -> np.ndarray:
        """Generalized force without contact: B u + J_push^T f_ext - (C qd + G) (a new array)."""
        b = self.applied_force(tau, f_ext) - self.nle
        return b
