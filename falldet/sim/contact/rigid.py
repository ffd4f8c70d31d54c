"""Rigid hybrid contact: constrained dynamics per contact mode, unilateral forces, Coulomb friction, impacts.

:class:`RigidMode` is the discrete state (held points, slip direction, anchors); :class:`RigidContact`
solves a mode's accelerations and ground reactions (a sticking mode by Pinocchio's ``forwardDynamics``,
a sliding one by an LU solve of its KKT system), gives the witnesses of its switches, and picks the
consistent mode and the plastic impact at an event. The foot's terms come from
:class:`~falldet.sim.contact.foot.FootDynamics`. Painlevé's paradox (a sliding mode whose normal response
is not positive) is resolved by the rules of :mod:`falldet.sim.contact.painleve`: such a sliding mode is
never chosen, and a foot sliding into it stops by a tangential impact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from falldet.errors import SimulationError
from falldet.schema import CONTACT_FORCE_COLUMNS, ContactMode
from falldet.sim.contact.foot import HEEL, TOE, FootDynamics
from falldet.sim.contact.painleve import PAINLEVE, normal_response, response_margin

__all__ = ["FRICTION_LIMIT", "RIGID_WITNESSES", "SLIP_STOP", "TOUCHDOWN", "UNLOAD", "RigidContact", "RigidMode"]

#: Witnesses of a contact point's events, indexed by HEEL, TOE.
UNLOAD = ("heel_unload", "toe_unload")  # a held point's normal force falls to zero
TOUCHDOWN = ("heel_touchdown", "toe_touchdown")  # a lifted point reaches the ground
FRICTION_LIMIT = "friction_limit"  # the tangential force of a sticking foot reaches the cone
SLIP_STOP = "slip_stop"  # a sliding point stops
#: The rigid contact's witnesses, in the order of :meth:`RigidContact.witness_values` (PAINLEVE: a sliding
#: mode's normal response reaches zero, :mod:`falldet.sim.contact.painleve`).
RIGID_WITNESSES = (*UNLOAD, *TOUCHDOWN, FRICTION_LIMIT, SLIP_STOP, PAINLEVE)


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
                out[6] = self.normal_margin(fd, mode)
        return out

    def normal_margin(self, fd: FootDynamics, mode: RigidMode) -> float:
        """A sliding mode's normal-response margin (1/kg): positive while its forces are unique and consistent."""
        return response_margin(normal_response(fd.M, fd.Jc, mode.normal_rows, mode.tangent_rows, self.friction,
                                               mode.slip))

    def tangential_impact(self, fd: FootDynamics, mode: RigidMode, q: np.ndarray, v: np.ndarray) -> bool:
        """Impact without collision (v in place) when ``mode`` slides with a non-positive normal response.

        ``mode`` is the mode before the event. The sliding points stop by :meth:`impact`'s sticking
        impulse, compressive and inside the friction cone there (:mod:`falldet.sim.contact.painleve`). True if
        v changed; False when the mode is not sliding, its normal response is positive, or it is at rest.
        """
        if mode.slip == 0:
            return False
        fd.update(q, v)
        if self.normal_margin(fd, mode) > 0.0 or abs(fd.vel[mode.tangent_rows[0]]) <= self.velocity_tol:
            return False
        self.impact(fd, self.touching(fd), v)
        fd.update(q, v)
        return True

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
        friction cone, and a sliding foot slides (or starts to) the way its friction opposes, with a positive normal
        response (:mod:`falldet.sim.contact.painleve`)."""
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
        if not (mode.slip * fd.vel[row] > velocity_tol or mode.slip * accel_x >= -accel_tol):
            return False
        return self.normal_margin(fd, mode) > 0.0  # else Painlevé's paradox: no unique consistent sliding


def _subsets(touching: tuple[bool, bool]) -> list[tuple[bool, bool]]:
    """The (heel on, toe on) sets of held points among the touching ones, largest first."""
    subsets = [(h, t) for h in (True, False) for t in (True, False)
               if (touching[HEEL] or not h) and (touching[TOE] or not t)]
    return sorted(subsets, key=lambda c: -(c[0] + c[1]))
