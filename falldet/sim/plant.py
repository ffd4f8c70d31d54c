"""BipedPlant: the four-link biped on the ground, as a block.

Continuous state (q, v) (plus the compliant ground's two anchors); inputs joint
torques (ankle, knee, hip) and the external force (x, z) on the torso; outputs the
state, the heel and toe ground reactions (world frame, on the foot) and the contact
mode. The contact model (``rigid`` or ``compliant``) is chosen at construction.
The block holds parameters only; the Pinocchio terms and the last solve live in each
context's :class:`PlantScratch`.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from falldet.model import Robot
from falldet.schema import CONTACT_FORCE_COLUMNS, EXTERNAL_FORCE_COLUMNS, JOINT_NAMES, ContactMode
from falldet.sim.contact import RIGID_WITNESSES, TOUCHDOWN, CompliantContact, FootDynamics, RigidContact, RigidMode
from falldet.sim.framework import Context, System


class PlantScratch:
    """A plant context's cache: the Pinocchio terms, the last solve (qdd, forces, anchor rates) and its key.

    ``key`` is what the solve depends on: the discrete state (by identity: a mode is
    replaced, never changed in place), the continuous state and both inputs (as bytes).
    The integrator's last stage and the witness check that follows it ask for the same
    key, so the second solve is spared.
    """

    __slots__ = ("dyn", "qdd", "forces", "anchor_rate", "key")

    def __init__(self, robot: Robot, num_contact_states: int) -> None:
        self.dyn = FootDynamics(robot)
        self.qdd = np.zeros(robot.model.nv)
        self.forces = np.zeros(len(CONTACT_FORCE_COLUMNS))
        self.anchor_rate = np.zeros(num_contact_states)
        self.key: tuple = ()


class BipedPlant(System):
    """Pinocchio-based biped with rigid hybrid or compliant foot-ground contact."""

    def __init__(self, robot: Robot, contact: RigidContact | CompliantContact, q0: np.ndarray,
                 v0: np.ndarray | None = None, name: str = "plant") -> None:
        super().__init__(name)
        self.robot = robot
        self.contact = contact
        self.nq = robot.model.nq
        self.q0 = np.asarray(q0, dtype=float).copy()
        self.v0 = np.zeros(self.nq) if v0 is None else np.asarray(v0, dtype=float).copy()
        self.rigid = isinstance(contact, RigidContact)
        self.tau_port = self.declare_input_port("tau", len(JOINT_NAMES))
        self.f_ext_port = self.declare_input_port("f_ext", len(EXTERNAL_FORCE_COLUMNS))
        self.declare_continuous_state(2 * self.nq + contact.num_states)
        self.state_port = self.declare_output_port("state", 2 * self.nq, self._calc_state, feedthrough=False)
        self.forces_port = self.declare_output_port("contact_forces", len(CONTACT_FORCE_COLUMNS), self._calc_forces)
        if self.rigid:
            self.mode_port = self.declare_output_port("contact_mode", 1, self._calc_mode_rigid, feedthrough=False)
            self.declare_witnesses(RIGID_WITNESSES, self._rigid_witnesses, self._on_rigid_event)
        else:
            self.mode_port = self.declare_output_port("contact_mode", 1, self._calc_mode_compliant)
            self.declare_witnesses(TOUCHDOWN, self._heights, self._reset_anchor)

    # ------------------------------------------------------------------ state
    def create_scratch(self) -> PlantScratch:
        return PlantScratch(self.robot, self.contact.num_states)

    def _initial_points(self) -> np.ndarray:
        """Heel and toe (x, z) at the initial state, stacked as :attr:`FootDynamics.pos`."""
        dyn = FootDynamics(self.robot)
        dyn.update(self.q0, self.v0)
        return dyn.pos

    def initial_continuous_state(self) -> np.ndarray:
        x = np.concatenate([self.q0, self.v0, np.zeros(self.contact.num_states)])
        if not self.rigid:
            x[2 * self.nq:] = self._initial_points()[0::2]
        return x

    def initial_discrete_state(self) -> RigidMode | None:
        if not self.rigid:
            return None
        pos = self._initial_points()
        heel_down, toe_down = (bool(pos[i] <= self.contact.ground_tol) for i in (1, 3))
        return RigidMode(ContactMode.of_contacts(heel_down, toe_down), 0, pos[0::2])

    # ------------------------------------------------------------------ dynamics
    def _solve(self, ctx: Context) -> PlantScratch:
        """The context's scratch with qdd and forces for its state, mode and inputs (one Pinocchio pass, memoised)."""
        s: PlantScratch = ctx.scratch
        x = ctx.x
        tau, f_ext = self.tau_port.value(ctx), self.f_ext_port.value(ctx)
        key = (ctx.discrete, x.tobytes(), tau.tobytes(), f_ext.tobytes())
        if key == s.key:
            return s
        nq = self.nq
        dyn = s.dyn
        dyn.update(x[:nq], x[nq: 2 * nq])
        if self.rigid:
            self.contact.solve(dyn, ctx.discrete, tau, f_ext, s.qdd, s.forces)
        else:
            self.contact.forces(dyn, x[2 * nq:], s.forces, s.anchor_rate)
            b = dyn.free_force(tau, f_ext)
            b += s.forces @ dyn.Jc
            s.qdd[:] = lapack.dgesv(dyn.M, b)[2]
        s.key = key
        return s

    def calc_derivatives(self, ctx: Context, out: np.ndarray) -> None:
        nq = self.nq
        s = self._solve(ctx)
        out[:nq] = ctx.x[nq: 2 * nq]
        out[nq: 2 * nq] = s.qdd
        if not self.rigid:
            out[2 * nq:] = s.anchor_rate

    def _calc_state(self, ctx: Context, out: np.ndarray) -> None:
        out[:] = ctx.x[: 2 * self.nq]

    def _calc_forces(self, ctx: Context, out: np.ndarray) -> None:
        out[:] = self._solve(ctx).forces

    def _calc_mode_rigid(self, ctx: Context, out: np.ndarray) -> None:
        out[0] = ctx.discrete.contact

    def _calc_mode_compliant(self, ctx: Context, out: np.ndarray) -> None:
        out[0] = CompliantContact.mode_of(self._solve(ctx).forces)

    def accelerations(self, ctx: Context) -> np.ndarray:
        """qdd for the context (a copy), for tests and diagnostics."""
        return self._solve(ctx).qdd.copy()

    # ------------------------------------------------------------------ events
    def _rigid_witnesses(self, ctx: Context) -> np.ndarray:
        s = self._solve(ctx)
        return self.contact.witness_values(s.dyn, ctx.discrete, s.forces)

    def _on_rigid_event(self, ctx: Context, name: str) -> bool:
        """Impact and new mode; True (ask to be called again) when the velocity or the mode changed.

        The mode's consistency check uses the torque input, which depends on the velocity
        an impact just changed: the next call sees the torque of the post-impact state and
        decides again from the mode before the event (recorded in the mode, see
        :class:`RigidMode`), without a second impact. It settles once the choice repeats.
        """
        nq = self.nq
        q, v = ctx.x[:nq], ctx.x[nq: 2 * nq]
        current: RigidMode = ctx.discrete
        dyn = ctx.scratch.dyn
        again = current.event is not None and current.event[:2] == (ctx.time, name)
        before = current.event[2] if again else current.without_event()
        impacted = not again and self.contact.touch_down(dyn, before, q, v)
        chosen = self.contact.select_mode(dyn, before, q, v, self.tau_port.value(ctx), self.f_ext_port.value(ctx),
                                          name)
        chosen.event = (ctx.time, name, before)
        ctx.discrete = chosen
        ctx.scratch.key = ()  # the mode selection moved the Pinocchio terms
        return impacted or (chosen.contact, chosen.slip) != (current.contact, current.slip)

    def _heights(self, ctx: Context) -> np.ndarray:
        return self._solve(ctx).dyn.pos[1::2].copy()

    def _reset_anchor(self, ctx: Context, name: str) -> None:
        """Touchdown: the tangential spring starts unstretched."""
        point = TOUCHDOWN.index(name)
        ctx.x[2 * self.nq + point] = self._solve(ctx).dyn.pos[2 * point]

    # ------------------------------------------------------------------ energy
    def energy(self, ctx: Context) -> float:
        """Kinetic + gravitational + ground-spring energy (J)."""
        q, v = ctx.x[: self.nq], ctx.x[self.nq: 2 * self.nq]
        total = self.robot.energy(q, v)
        if not self.rigid:
            total += self.contact.spring_energy(self._solve(ctx).dyn, ctx.x[2 * self.nq:])
        return total
