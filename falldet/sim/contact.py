"""Foot-ground contact: the rigid hybrid model and the compliant spring-damper model.

Both share :class:`FootDynamics`, which evaluates the terms of eq. (1)-(2): the
joint-space inertia D (Pinocchio's CRBA; its inverse by the ABA-based ``computeMinverse``
for impacts), the bias C qd + G (``nonLinearEffects``), the push point's Jacobian (a
Pinocchio frame query), and the heel and toe positions, velocities, Jacobian rows and drift
Jdot qd in closed form on the foot (checked against Pinocchio's frames at construction). The
rigid solve of a sticking mode is Pinocchio's ``forwardDynamics``, the compliant one its ABA.
The ground is the plane z = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from falldet.errors import SimulationError, URDFError
from falldet.model import LWA, Robot
from falldet.schema import CONTACT_FORCE_COLUMNS, FIRST_ACTUATED, ContactMode

HEEL, TOE = 0, 1  # indices of the two contact points
FOOT_PITCH = FIRST_ACTUATED - 1  # q index of the foot's pitch, the planar base's rotation
#: Witnesses of a contact point's events, indexed by HEEL, TOE.
UNLOAD = ("heel_unload", "toe_unload")  # a held point's normal force falls to zero
TOUCHDOWN = ("heel_touchdown", "toe_touchdown")  # a lifted point reaches the ground
FRICTION_LIMIT = "friction_limit"  # the tangential force of a sticking foot reaches the cone
SLIP_STOP = "slip_stop"  # a sliding point stops
#: The rigid contact's witnesses, in the order of :meth:`RigidContact.witness_values`.
RIGID_WITNESSES = (*UNLOAD, *TOUCHDOWN, FRICTION_LIMIT, SLIP_STOP)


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
        # rotation about +y: (x, z) -> (c x + s z, -s x + c z); d/dpitch of it is (z', -x')
        hx, hz = c * hx + s * hz, c * hz - s * hx
        tx, tz = c * tx + s * tz, c * tz - s * tx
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


# =========================================================================== rigid

class RigidMode:
    """Discrete state of the rigid contact: held points, slip direction, anchors.

    The constraint rows (into the stacked heel x, heel z, toe x, toe z) are fixed per
    mode, so they are worked out once here and not at every evaluation. A mode is
    replaced at an event, never changed in place.

    ``event`` is ``(time, witness name, mode before)`` of the event that chose this mode,
    set by the plant's handler as it makes the mode the state (None for an initial mode):
    a handler called again at that event decides again from the mode before it, so a
    point released at this event is not taken for a new touchdown.
    """

    __slots__ = ("contact", "slip", "anchor", "anchor_list", "rows", "row_list", "normal_rows", "tangent_rows",
                 "heel_on", "toe_on", "event")

    def __init__(self, contact: ContactMode, slip: int = 0, anchor_x: np.ndarray | None = None) -> None:
        self.contact = ContactMode(contact)
        self.event: tuple[float, str, RigidMode] | None = None
        self.slip = int(slip)
        self.heel_on = self.contact in (ContactMode.FLAT, ContactMode.HEEL)
        self.toe_on = self.contact in (ContactMode.FLAT, ContactMode.TOE)
        anchor_x = np.zeros(2) if anchor_x is None else anchor_x
        self.anchor = np.array([anchor_x[0], 0.0, anchor_x[1], 0.0])
        rows = []
        for point, on in ((HEEL, self.heel_on), (TOE, self.toe_on)):
            if not on:
                continue
            # sticking: one tangential row holds the foot (the toe's would be redundant in flat contact)
            if self.slip == 0 and (point == HEEL or not self.heel_on):
                rows.append(2 * point)
            rows.append(2 * point + 1)
        self.rows = np.array(rows, dtype=int)
        self.row_list = rows  # the same as plain ints, and the anchor as floats, for the solve's float arithmetic
        self.anchor_list = self.anchor.tolist()
        self.normal_rows = np.array([r for r in rows if r % 2 == 1], dtype=int)
        self.tangent_rows = self.normal_rows - 1

    def active(self) -> tuple[bool, bool]:
        return self.heel_on, self.toe_on

    def without_event(self) -> RigidMode:
        """The same mode without the record of the event that chose it (so records do not chain)."""
        return RigidMode(self.contact, self.slip, self.anchor[0::2])

    def __repr__(self) -> str:
        return f"RigidMode({self.contact.name}, slip={self.slip})"


@dataclass
class RigidContact:
    """Hybrid rigid contact: constrained dynamics per mode, unilateral forces, Coulomb friction.

    In a mode, the held points obey J qdd + Jdot qd = -Kd J qd - Kp (p - p0) (a light
    Baumgarte term against drift); the multipliers are the ground reactions. Switches:
    a normal force reaching zero (the centre of pressure reaching the heel or toe, or
    lift-off), a lifted point touching down (plastic impact map), the friction bound
    being reached (slip, with friction -mu sgn(v) f_n) and a sliding point stopping.
    """

    friction: float = 0.8
    baumgarte: float = 20.0  # rad/s; Kp = b^2, Kd = 2 b
    ground_tol: float = 1e-6  # m: a point this close to the ground counts as touching
    velocity_tol: float = 1e-4  # m/s: a contact point slower than this is at rest (a held point drifts ~1e-6)
    impulse_tol: float = 1e-9  # N s: round-off on impulses

    num_states = 0

    def solve(self, fd: FootDynamics, mode: RigidMode, tau: np.ndarray, f_ext: np.ndarray,
              qdd: np.ndarray, forces: np.ndarray) -> None:
        """Accelerations and ground reactions (f_heel_x, f_heel_z, f_toe_x, f_toe_z) in a mode.

        M qdd = b + W^T lam and G qdd = rhs, with W = G when sticking and W = G_n - mu s G_t
        for the normal rows when sliding. Sticking (the common case, W = G) goes to
        Pinocchio's ``forwardDynamics``: a Cholesky factorisation of M and of the Schur
        complement G M^-1 G^T in C++, one call; sliding (unsymmetric) to one LU solve of the
        KKT matrix [[M, -W^T], [G, 0]].
        """
        forces[:] = 0.0
        rows = mode.rows
        if not rows.size:
            qdd[:] = lapack.dgesv(fd.M, fd.applied_force(tau, f_ext) - fd.nle)[2]
            return
        kp, kd = self.baumgarte**2, 2.0 * self.baumgarte
        pos, vel, drift, anchor = fd.pos.tolist(), fd.vel.tolist(), fd.drift.tolist(), mode.anchor_list
        # G qdd = rhs with rhs = -drift - Kd v - Kp (p - p0): the held points' Baumgarte-stabilised constraint
        rhs = [-(drift[r] + kd * vel[r] + kp * (pos[r] - anchor[r])) for r in mode.row_list]
        G = fd.Jc[rows]
        if mode.slip == 0:
            qdd[:] = pin.forwardDynamics(fd.model, fd.data, fd.applied_force(tau, f_ext), G, np.negative(rhs))
            lam = fd.data.lambda_c
        else:
            W = G - (self.friction * mode.slip) * fd.Jc[mode.tangent_rows]
            n, k = fd.nv, rows.size
            kkt, kkt_rhs = fd.kkt[k], fd.kkt_rhs[k]
            kkt[:n, :n] = fd.M
            kkt[:n, n:] = -W.T
            kkt[n:, :n] = G
            kkt_rhs[:n] = fd.applied_force(tau, f_ext)
            kkt_rhs[:n] -= fd.nle
            kkt_rhs[n:] = rhs
            sol = lapack.dgesv(kkt, kkt_rhs)[2]
            qdd[:] = sol[:n]
            lam = sol[n:]
        forces[rows] = lam
        if mode.slip:
            forces[mode.tangent_rows] = -self.friction * mode.slip * forces[mode.normal_rows]
        elif mode.contact == ContactMode.FLAT:
            tangential, heel_z, toe_z = float(forces[0]), float(forces[1]), float(forces[3])
            total = heel_z + toe_z
            share = heel_z / total if abs(total) > 1e-12 else 0.5
            forces[0] = tangential * share  # split the foot's friction like the normal load
            forces[2] = tangential * (1.0 - share)

    # ---------------------------------------------------------------- events
    def witness_values(self, fd: FootDynamics, mode: RigidMode, forces: np.ndarray) -> np.ndarray:
        """Zero crossings (falling) are switches: normal forces, gaps, friction margin, slip speed.

        One value per name of :data:`RIGID_WITNESSES`, in that order.
        """
        out = np.ones(len(RIGID_WITNESSES))
        # a lifted point's gap, shifted by the touching tolerance: a point released at an event sits at z = 0 to
        # round-off, and were it -1e-18 the falling witness would start negative and never see it sink
        if mode.heel_on:
            out[0] = forces[1]
        else:
            out[2] = fd.pos[1] + self.ground_tol
        if mode.toe_on:
            out[1] = forces[3]
        else:
            out[3] = fd.pos[3] + self.ground_tol
        if mode.contact != ContactMode.FLIGHT:
            if mode.slip == 0:
                out[4] = self.friction * (forces[1] + forces[3]) - abs(forces[0] + forces[2])
            else:
                out[5] = mode.slip * fd.vel[mode.tangent_rows[0]]
        return out

    def impact(self, fd: FootDynamics, touching: tuple[bool, bool], v: np.ndarray) -> RigidMode:
        """Plastic impact of the touching points (v changed in place); returns the impact's mode.

        Candidates, largest set of held points first: sticking (every held point stops),
        then sliding (the normal impulse stops the fall, friction ``-mu s`` opposes the
        sliding ``s``, see :meth:`_slide_direction`). The first consistent one is applied:
        no normal impulse pulls on the ground, a sticking impulse lies in the friction
        cone, a sliding point does not reverse, a point let go does not move into the
        ground. A frictionless impact is the last resort (a Coulomb impact can have no
        solution).
        """
        minv = fd.minv()
        for friction in (self.friction, 0.0):
            for heel_on, toe_on in _subsets(touching):
                contact = ContactMode.of_contacts(heel_on, toe_on)
                if contact == ContactMode.FLIGHT:
                    if self._impact_consistent(fd, RigidMode(contact), np.zeros(0), v, touching, friction):
                        return RigidMode(contact)
                    continue
                sticking = RigidMode(contact, 0, fd.pos[0::2])
                impulse, v_after = self._impulse(fd, minv, sticking, friction, v)
                if friction and self._impact_consistent(fd, sticking, impulse, v_after, touching, friction):
                    v[:] = v_after
                    return sticking
                tangential = float(impulse[~np.isin(sticking.rows, sticking.normal_rows)].sum())
                sliding = RigidMode(contact, self._slide_direction(fd, sticking, tangential), fd.pos[0::2])
                impulse, v_after = self._impulse(fd, minv, sliding, friction, v)
                if self._impact_consistent(fd, sliding, impulse, v_after, touching, friction):
                    v[:] = v_after
                    return sliding
        raise SimulationError(f"no plastic impact of the contact points (heel, toe) = {touching} is consistent "
                              f"at v = {v.tolist()}")

    def _impulse(self, fd: FootDynamics, minv: np.ndarray, mode: RigidMode, friction: float,
                 v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Impulses on the mode's rows (its points stop: G v+ = 0) and the velocity after them."""
        G = fd.Jc[mode.rows]
        W = G if mode.slip == 0 else G - (friction * mode.slip) * fd.Jc[mode.tangent_rows]
        impulse = lapack.dgesv(G @ minv @ W.T, -(G @ v))[2]
        return impulse, v + minv @ (W.T @ impulse)

    def _impact_consistent(self, fd: FootDynamics, mode: RigidMode, impulse: np.ndarray, v_after: np.ndarray,
                           touching: tuple[bool, bool], friction: float) -> bool:
        tol = self.velocity_tol
        vel_after = fd.Jc @ v_after
        is_normal = np.isin(mode.rows, mode.normal_rows)
        normal = impulse[is_normal]
        if np.any(normal < -self.impulse_tol):
            return False  # it would pull on the ground
        for point, on in zip((HEEL, TOE), mode.active(), strict=True):
            if touching[point] and not on and vel_after[2 * point + 1] < -tol:
                return False  # a point let go would sink
        if mode.contact == ContactMode.FLIGHT or not friction:
            return True
        if mode.slip == 0:  # inside the friction cone
            return bool(np.abs(impulse[~is_normal]).sum() <= friction * normal.sum() + self.impulse_tol)
        return bool(mode.slip * vel_after[mode.tangent_rows[0]] >= -tol)  # friction slows sliding, never reverses it

    def _slide_direction(self, fd: FootDynamics, mode: RigidMode, tangential: float) -> int:
        """Direction in which the foot slides on the ground (+1 along +x) in a mode's contact.

        The tangential velocity's sign at the held points (a rigid foot's held points move
        alike), or, when they are at rest (within ``velocity_tol``), the opposite of the
        sticking tangential force or impulse ``tangential`` that the friction cone could not
        supply. Never a trial of both signs, which round-off would decide.
        """
        velocity = fd.vel[mode.tangent_rows[0]]
        if abs(velocity) > self.velocity_tol:
            return 1 if velocity > 0 else -1
        return -1 if tangential > 0 else 1

    def touching(self, fd: FootDynamics) -> tuple[bool, bool]:
        """Whether heel and toe are on the ground (within ``ground_tol``)."""
        return bool(fd.pos[1] <= self.ground_tol), bool(fd.pos[3] <= self.ground_tol)

    def touch_down(self, fd: FootDynamics, mode: RigidMode, q: np.ndarray, v: np.ndarray) -> bool:
        """Impact (v in place) when a point ``mode`` does not hold touches the ground moving into it.

        ``mode`` is the mode before the event. A point it held and released at this event,
        or one resting on the ground with no approach speed, is no touchdown. True if v changed.
        """
        fd.update(q, v)
        touching = self.touching(fd)
        arriving = [t and not held and fd.vel[2 * point + 1] < 0.0
                    for point, (t, held) in enumerate(zip(touching, mode.active(), strict=True))]
        if not any(arriving):
            return False
        self.impact(fd, touching, v)
        fd.update(q, v)
        return True

    def select_mode(self, fd: FootDynamics, mode: RigidMode, q: np.ndarray, v: np.ndarray,
                    tau: np.ndarray, f_ext: np.ndarray, event: str | None = None) -> RigidMode:
        """After an event (and its impact, :meth:`touch_down`): the consistent mode, from the mode before it.

        Candidates are the subsets of the touching points, largest first, each sticking
        and then sliding in the direction :meth:`_slide_direction` gives; the first
        consistent one (:meth:`_consistent`) is the new mode. ``event`` is the name of the
        witness that fired (one of :data:`RIGID_WITNESSES`): at the crossing its value is
        zero to round-off, so the state it rules out (the unloading point held, sticking
        at the friction limit) is excluded outright; otherwise round-off could keep it,
        with the witness no longer armed to see the force turn tensile or the friction
        leave the cone.
        """
        fd.update(q, v)
        touching = self.touching(fd)
        candidates = _subsets(touching)
        if event in UNLOAD:  # this point's normal force reached zero: it lets go
            released = UNLOAD.index(event)
            candidates = [c for c in candidates if not c[released]]
        qdd, forces = np.zeros_like(v), np.zeros(len(CONTACT_FORCE_COLUMNS))
        for heel_on, toe_on in candidates:
            contact = ContactMode.of_contacts(heel_on, toe_on)
            trial = RigidMode(contact, 0, fd.pos[0::2])
            self.solve(fd, trial, tau, f_ext, qdd, forces)
            if contact == ContactMode.FLIGHT:
                if self._consistent(fd, trial, qdd, forces, touching):
                    return trial
                continue
            # at the friction limit the sticking contact slides: its force just left the cone
            at_limit = event == FRICTION_LIMIT and contact == mode.contact and mode.slip == 0
            if not at_limit and self._consistent(fd, trial, qdd, forces, touching):
                return trial
            trial = RigidMode(contact, self._slide_direction(fd, trial, forces[0] + forces[2]), fd.pos[0::2])
            self.solve(fd, trial, tau, f_ext, qdd, forces)
            if self._consistent(fd, trial, qdd, forces, touching):
                return trial
        raise SimulationError(f"no contact mode is consistent after the event '{event}' from {mode} "
                              f"(heel, toe touching: {touching})")

    @property
    def accel_tol(self) -> float:
        """m/s^2: what Baumgarte may ask of a point at rest within the tolerances (~4e-3 by default)."""
        return self.baumgarte * (2.0 * self.velocity_tol + self.baumgarte * self.ground_tol)

    def _consistent(self, fd: FootDynamics, mode: RigidMode, qdd: np.ndarray, forces: np.ndarray,
                    touching: tuple[bool, bool]) -> bool:
        """A mode is consistent when its held points push on the ground, a touching point it lets go does not
        accelerate into the ground (unless it is clearly rising), a sticking foot is at rest with its force in the
        friction cone, and a sliding foot slides (or starts to) the way its friction opposes."""
        eps, accel_tol, velocity_tol = 1e-9, self.accel_tol, self.velocity_tol
        for point, on in ((HEEL, mode.heel_on), (TOE, mode.toe_on)):
            if on and forces[2 * point + 1] < -eps:
                return False
            if touching[point] and not on:
                accel_z = fd.Jc[2 * point + 1] @ qdd + fd.drift[2 * point + 1]
                if accel_z < -accel_tol and fd.vel[2 * point + 1] <= velocity_tol:
                    return False
        if mode.contact == ContactMode.FLIGHT:
            return True
        row = mode.tangent_rows[0]
        if mode.slip == 0:
            return (abs(fd.vel[row]) <= velocity_tol
                    and abs(forces[0] + forces[2]) <= self.friction * (forces[1] + forces[3]) + eps)
        accel_x = fd.Jc[row] @ qdd + fd.drift[row]
        return mode.slip * fd.vel[row] > velocity_tol or mode.slip * accel_x >= -accel_tol


def _subsets(touching: tuple[bool, bool]) -> list[tuple[bool, bool]]:
    """The (heel on, toe on) sets of held points among the touching ones, largest first."""
    subsets = [(h, t) for h in (True, False) for t in (True, False)
               if (touching[HEEL] or not h) and (touching[TOE] or not t)]
    return sorted(subsets, key=lambda c: -(c[0] + c[1]))


# =========================================================================== compliant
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
