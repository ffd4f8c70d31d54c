"""BipedPlant: the four-link biped on the ground, as a block.

Continuous state (q, v) (plus the compliant ground's two anchors); inputs joint
torques (ankle, knee, hip) and the external force (x, z) on the torso; outputs the
state, the heel and toe ground reactions (world frame, on the foot) and the contact
mode. The contact model (``rigid`` or ``compliant``) is chosen at construction.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from falldet.model import Robot
from falldet.schema import ContactMode
from falldet.sim.contact import CompliantContact, FootDynamics, RigidContact, RigidMode
from falldet.sim.framework import Context, System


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
        self.dyn = FootDynamics(robot)
        self._qdd = np.zeros(self.nq)
        self._forces = np.zeros(4)
        self._anchor_rate = np.zeros(2)
        self._stamp: tuple = (None, None)
        self.tau_port = self.declare_input_port("tau", 3)
        self.f_ext_port = self.declare_input_port("f_ext", 2)
        self.declare_continuous_state(2 * self.nq + contact.num_states)
        self._stamp_x = np.full(self.num_continuous_states, np.nan)
        self.state_port = self.declare_output_port("state", 2 * self.nq, self._calc_state, feedthrough=False)
        self.forces_port = self.declare_output_port("contact_forces", 4, self._calc_forces)
        if self.rigid:
            self.mode_port = self.declare_output_port("contact_mode", 1, self._calc_mode_rigid, feedthrough=False)
            names = ("heel_unload", "toe_unload", "heel_touchdown", "toe_touchdown", "friction_limit", "slip_stop")
            self.declare_witnesses(names, self._rigid_witnesses, self._on_rigid_event)
        else:
            self.mode_port = self.declare_output_port("contact_mode", 1, self._calc_mode_compliant)
            self.declare_witnesses(("heel_touchdown", "toe_touchdown"), self._heights, self._reset_anchor)

    # ------------------------------------------------------------------ state
    def initial_continuous_state(self) -> np.ndarray:
        x = np.concatenate([self.q0, self.v0, np.zeros(self.contact.num_states)])
        if not self.rigid:
            self.dyn.update(self.q0, self.v0)
            x[2 * self.nq:] = self.dyn.pos[0::2]
        return x

    def initial_discrete_state(self) -> RigidMode | None:
        if not self.rigid:
            return None
        self.dyn.update(self.q0, self.v0)
        heel_down, toe_down = (bool(self.dyn.pos[i] <= self.contact.ground_tol) for i in (1, 3))
        return RigidMode(ContactMode.of_contacts(heel_down, toe_down), 0, self.dyn.pos[0::2])

    # ------------------------------------------------------------------ dynamics
    def _solve(self, ctx: Context) -> None:
        """Fill self._qdd and self._forces for the context (one Pinocchio pass).

        The integrator's last stage and the witness check that follows it ask for the
        same (t, x, mode); a one-entry memo spares the second solve.
        """
        stamp = (ctx.time, ctx.discrete)
        if stamp == self._stamp and np.array_equal(ctx.x, self._stamp_x):
            return
        q, v = ctx.x[: self.nq], ctx.x[self.nq: 2 * self.nq]
        self.dyn.update(q, v)
        tau, f_ext = ctx.inputs[0], ctx.inputs[1]
        if self.rigid:
            self.contact.solve(self.dyn, ctx.discrete, tau, f_ext, self._qdd, self._forces)
        else:
            self.contact.forces(self.dyn, ctx.x[2 * self.nq:], self._forces, self._anchor_rate)
            b = self.dyn.free_force(tau, f_ext)
            b += self._forces @ self.dyn.Jc
            self._qdd[:] = lapack.dgesv(self.dyn.M, b)[2]
        self._stamp = stamp
        self._stamp_x[:] = ctx.x

    def calc_derivatives(self, ctx: Context, out: np.ndarray) -> None:
        nq = self.nq
        self._solve(ctx)
        out[:nq] = ctx.x[nq: 2 * nq]
        out[nq: 2 * nq] = self._qdd
        if not self.rigid:
            out[2 * nq:] = self._anchor_rate

    def _calc_state(self, ctx: Context, out: np.ndarray) -> None:
        out[:] = ctx.x[: 2 * self.nq]

    def _calc_forces(self, ctx: Context, out: np.ndarray) -> None:
        self._solve(ctx)
        out[:] = self._forces

    def _calc_mode_rigid(self, ctx: Context, out: np.ndarray) -> None:
        out[0] = ctx.discrete.contact

    def _calc_mode_compliant(self, ctx: Context, out: np.ndarray) -> None:
        self._solve(ctx)
        out[0] = CompliantContact.mode_of(self._forces)

    def accelerations(self, ctx: Context) -> np.ndarray:
        """qdd for the context (a copy), for tests and diagnostics."""
        self._solve(ctx)
        return self._qdd.copy()

    # ------------------------------------------------------------------ events
    def _rigid_witnesses(self, ctx: Context) -> np.ndarray:
        self._solve(ctx)
        return self.contact.witness_values(self.dyn, ctx.discrete, self._forces)

    def _on_rigid_event(self, ctx: Context, index: int) -> bool:
        """Impact and new mode; True (ask to be called again) while the mode or velocity changes.

        The mode's consistency check uses the torque input, which depends on the velocity
        an impact just changed; the second call sees the torque of the post-impact state.
        """
        q, v = ctx.x[: self.nq], ctx.x[self.nq: 2 * self.nq]
        before, v_before = ctx.discrete, v.copy()
        ctx.discrete = self.contact.select_mode(self.dyn, before, q, v, ctx.inputs[0], ctx.inputs[1], index)
        changed = (ctx.discrete.contact, ctx.discrete.slip) != (before.contact, before.slip)
        return changed or not np.array_equal(v, v_before)

    def _heights(self, ctx: Context) -> np.ndarray:
        self.dyn.update(ctx.x[: self.nq], ctx.x[self.nq: 2 * self.nq])
        return self.dyn.pos[1::2].copy()

    def _reset_anchor(self, ctx: Context, point: int) -> None:
        """Touchdown: the tangential spring starts unstretched."""
        self.dyn.update(ctx.x[: self.nq], ctx.x[self.nq: 2 * self.nq])
        ctx.x[2 * self.nq + point] = self.dyn.pos[2 * point]

    # ------------------------------------------------------------------ energy
    def energy(self, ctx: Context) -> float:
        """Kinetic + gravitational + ground-spring energy (J)."""
        q, v = ctx.x[: self.nq], ctx.x[self.nq: 2 * self.nq]
        total = self.robot.energy(q, v)
        if not self.rigid:
            self.dyn.update(q, v)
            total += self.contact.spring_energy(self.dyn, ctx.x[2 * self.nq:])
        return total
