"""BipedPlant: the four-link biped on the ground, as a block.

Continuous state (q, v) (plus the compliant ground's two anchors); inputs joint
torques (ankle, knee, hip) and the external force (x, z) on the torso; outputs the
state, the heel and toe ground reactions (world frame, on the foot) and the contact
mode. The contact model (``rigid`` or ``compliant``) is chosen at construction.
The URDF's joint limits are mechanical stops (:class:`JointLimits`). The block holds
parameters only; the Pinocchio terms and the last solve live in each context's
:class:`PlantScratch`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from falldet.robots.model import Robot
from falldet.schema import CONTACT_FORCE_COLUMNS, EXTERNAL_FORCE_COLUMNS, FIRST_ACTUATED, JOINT_NAMES, ContactMode
from falldet.sim.contact.compliant import CompliantContact
from falldet.sim.contact.foot import FootDynamics
from falldet.sim.contact.rigid import RIGID_WITNESSES, TOUCHDOWN, RigidContact, RigidMode
from falldet.sim.engine.framework import Context, System


@dataclass(frozen=True)
class JointLimits:
    """The actuated joints' mechanical stops: a stiff one-sided spring with Hunt-Crossley damping.

    Beyond a limit by ``d`` (signed, rad) the stop adds ``-stiffness d - damping |d| qdot``
    to the joint torque, clipped so that it only pushes back (never holds the joint at
    the stop). Zero inside the range, so nothing changes unless a limit is reached, and
    continuous at engagement (the damping grows with the depth, Hunt & Crossley 1975), so
    there is no torque jump, only a kink, which witnesses at each limit locate in time.
    Why this and not a hybrid unilateral joint constraint with an impact map: it works
    unchanged under both contact models, adds no modes to the rigid contact's mode
    selection (joint stops times foot modes), and its dissipation is a smooth function of
    the impact speed (a coefficient of restitution that falls with speed, like a rubber
    bumper). The stiffness keeps a 300 N backward push within 0.02 rad of the knee stop.
    """

    lower: tuple[float, ...]  # rad, per actuated joint
    upper: tuple[float, ...]
    stiffness: float = 2.0e5  # N m/rad: ~75 kg at 1 m on the stop sinks 4e-3 rad
    damping: float = 1.0e5  # N m s/rad^2 (per rad of depth)
    _bounds: np.ndarray = field(init=False, repr=False, compare=False)  # (-lower, upper), for the witnesses

    def __post_init__(self) -> None:
        object.__setattr__(self, "_bounds", np.concatenate((np.negative(self.lower), self.upper)))

    @classmethod
    def of_model(cls, model: pin.Model, **parameters: float) -> JointLimits:
        """The URDF's position limits of the actuated joints (``model.lower/upperPositionLimit``)."""
        return cls(tuple(model.lowerPositionLimit[FIRST_ACTUATED:].tolist()),
                   tuple(model.upperPositionLimit[FIRST_ACTUATED:].tolist()), **parameters)

    @property
    def names(self) -> tuple[str, ...]:
        """Witness names, in the order of :meth:`witness_values`."""
        return (tuple(f"{joint}_lower_limit" for joint in JOINT_NAMES)
                + tuple(f"{joint}_upper_limit" for joint in JOINT_NAMES))

    def torques(self, q: np.ndarray, v: np.ndarray) -> list[float] | None:
        """The stops' torques on the actuated joints, or None while every joint is inside its range."""
        qs = q.tolist()
        for qi, low, high in zip(qs, self.lower, self.upper, strict=True):
            if not low <= qi <= high:
                break
        else:
            return None  # the common case, on the hot path: a few float comparisons
        out = [0.0] * len(qs)
        for i, (qi, vi, low, high) in enumerate(zip(qs, v.tolist(), self.lower, self.upper, strict=True)):
            if low <= qi <= high:
                continue
            depth = qi - high if qi > high else qi - low
            torque = -self.stiffness * depth - self.damping * abs(depth) * vi
            out[i] = min(torque, 0.0) if depth > 0 else max(torque, 0.0)
        return out

    def witness_values(self, q: np.ndarray) -> np.ndarray:
        """Distances to the lower and to the upper limits (negative beyond them)."""
        out = self._bounds.copy()
        n = len(self.lower)
        out[:n] += q
        out[n:] -= q
        return out

    def energy(self, q: np.ndarray) -> float:
        """Energy in the stops' springs (J)."""
        beyond = np.minimum(self.witness_values(q), 0.0)
        return 0.5 * self.stiffness * float(beyond @ beyond)


class PlantScratch:
    """A plant context's cache: the Pinocchio terms, the last solve (qdd, forces, anchor rates) and its key.

    ``key`` is what the solve depends on: the discrete state (by identity: a mode is
    replaced, never changed in place), the continuous state and both inputs (as bytes).
    The integrator's last stage and the witness check that follows it ask for the same
    key, so the second solve is spared.
    """

    __slots__ = ("dyn", "qdd", "forces", "anchor_rate", "tau", "key")

    def __init__(self, robot: Robot, num_contact_states: int) -> None:
        self.dyn = FootDynamics(robot)
        self.tau = np.zeros(len(JOINT_NAMES))  # joint torques with the stops' torques added
        self.qdd = np.zeros(robot.model.nv)
        self.forces = np.zeros(len(CONTACT_FORCE_COLUMNS))
        self.anchor_rate = np.zeros(num_contact_states)
        self.key: tuple = ()


class BipedPlant(System):
    """Pinocchio-based biped with rigid hybrid or compliant foot-ground contact."""

    def __init__(self, robot: Robot, contact: RigidContact | CompliantContact, q0: np.ndarray,
                 v0: np.ndarray | None = None, limits: JointLimits | None = None, name: str = "plant") -> None:
        super().__init__(name)
        self.robot = robot
        self.contact = contact
        self.limits = JointLimits.of_model(robot.model) if limits is None else limits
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
            self.declare_stiff()  # the ground springs (2e5 N/m) and the feedback on the light foot
        # the stops' torque has a kink at each limit: an event there makes the integrator restart on it
        self.declare_witnesses(self.limits.names, self._limit_distances, self._on_limit, direction=0)

    # ------------------------------------------------------------------ state
    def create_scratch(self) -> PlantScratch:
        return PlantScratch(self.robot, self.contact.num_states)

    def _initial_dynamics(self) -> FootDynamics:
        """The Pinocchio terms at the initial state (the initial-state methods get no context)."""
        dyn = FootDynamics(self.robot)
        dyn.update(self.q0, self.v0)
        return dyn

    def initial_continuous_state(self) -> np.ndarray:
        x = np.concatenate([self.q0, self.v0, np.zeros(self.contact.num_states)])
        if not self.rigid:
            x[2 * self.nq:] = self._initial_dynamics().pos[0::2]
        return x

    def initial_discrete_state(self) -> RigidMode | None:
        if not self.rigid:
            return None
        dyn = self._initial_dynamics()
        return RigidMode(ContactMode.of_contacts(*self.contact.touching(dyn)), 0, dyn.pos[0::2])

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
        q, v = x[:nq], x[nq: 2 * nq]
        dyn.update(q, v, inertia=self.rigid)
        tau = self._joint_torques(ctx, tau, q, v)
        if self.rigid:
            self.contact.solve(dyn, ctx.discrete, tau, f_ext, s.qdd, s.forces)
        else:
            self.contact.forces(dyn, x[2 * nq:], s.forces, s.anchor_rate)
            b = dyn.applied_force(tau, f_ext)
            b += s.forces @ dyn.Jc
            s.qdd[:] = dyn.forward_dynamics(q, v, b)
        s.key = key
        return s

    def _joint_torques(self, ctx: Context, tau: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The input torques plus the joint stops' (the input itself while no joint is at a stop)."""
        stops = self.limits.torques(q[FIRST_ACTUATED:], v[FIRST_ACTUATED:])
        if stops is None:
            return tau
        total = ctx.scratch.tau
        total[:] = stops
        total += tau
        return total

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
        # a point touching down, or a foot sliding into Painlevé's paradox (falldet.sim.contact.painleve): an impact
        impacted = not again and (self.contact.touch_down(dyn, before, q, v)
                                  or self.contact.tangential_impact(dyn, before, q, v))
        tau = self._joint_torques(ctx, self.tau_port.value(ctx), q, v)
        chosen = self.contact.select_mode(dyn, before, q, v, tau, self.f_ext_port.value(ctx), name)
        chosen.event = (ctx.time, name, before)
        ctx.discrete = chosen
        ctx.scratch.key = ()  # the mode selection moved the Pinocchio terms
        return impacted or (chosen.contact, chosen.slip) != (current.contact, current.slip)

    def _limit_distances(self, ctx: Context) -> np.ndarray:
        return self.limits.witness_values(ctx.x[FIRST_ACTUATED: self.nq])

    def _on_limit(self, ctx: Context, name: str) -> None:
        """A joint reaches or leaves a stop: nothing to change; the event puts a step boundary on the kink."""

    def _heights(self, ctx: Context) -> np.ndarray:
        return self._solve(ctx).dyn.pos[1::2].copy()

    def _reset_anchor(self, ctx: Context, name: str) -> None:
        """Touchdown: the tangential spring starts unstretched."""
        point = TOUCHDOWN.index(name)
        ctx.x[2 * self.nq + point] = self._solve(ctx).dyn.pos[2 * point]

    # ------------------------------------------------------------------ energy
    def energy(self, ctx: Context) -> float:
        """Kinetic + gravitational + joint-stop spring + ground-spring energy (J)."""
        q, v = ctx.x[: self.nq], ctx.x[self.nq: 2 * self.nq]
        total = self.robot.energy(q, v) + self.limits.energy(q[FIRST_ACTUATED:])
        if not self.rigid:
            total += self.contact.spring_energy(self._solve(ctx).dyn, ctx.x[2 * self.nq:])
        return total
