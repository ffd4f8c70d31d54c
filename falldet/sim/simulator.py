"""The simulator: adaptive embedded Runge-Kutta integration of a built diagram, with
breakpoints hit exactly, publish events on the step interpolant, and witness zero
crossings located in time and handled there (events).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import lapack

from falldet.errors import ConfigError, SimulationError
from falldet.sim.framework import Context, Diagram, OutputPort, System, Witness

#: How many times a witness handler may be called at one event (it asks to run again by returning True).
MAX_HANDLER_CALLS = 5
#: Rosenbrock: accepted steps a lagged Jacobian serves before it is recomputed (and after an event, one step).
#: At an event the one from before it serves that one step (it was taken off the kink), then a fresh one.
#: A Jacobian taken at a kink of the dynamics (a contact point exactly at touchdown, a friction force at its
#: cap) may miss a stiff term; with it the steps stay stable only when tiny, yet accepted, so only a refresh
#: gets rid of it. Rejected steps do not refresh it: near kinks they are about accuracy, and refreshing there
#: cost more than it saved (10 s compliant trajectory: 0.23 s with, 0.19 s without; ages 5-80 tried, 20 best).
JACOBIAN_MAX_AGE = 20


@dataclass(frozen=True)
class Tableau:
    """An explicit embedded Runge-Kutta pair whose last stage is at the new state (FSAL)."""

    name: str
    c: np.ndarray
    a: tuple[np.ndarray, ...]
    b: np.ndarray  # the propagated solution's weights
    e: np.ndarray  # b - b_embedded: the local error estimate's weights
    error_order: int  # order of the embedded solution + 1, for the step-size exponent

    def __post_init__(self) -> None:
        if not (np.array_equal(self.a[-1], self.b[:-1]) and self.b[-1] == 0.0 and self.c[-1] == 1.0):
            raise ValueError(f"tableau {self.name}: the simulator needs an FSAL pair (last stage = new state)")


# Dormand & Prince 1980, Hairer, Norsett & Wanner, Table 5.2: order 5 with an order-4 estimate.
_DP5_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
DOPRI5 = Tableau(
    "dopri5",
    np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0]),
    (np.array([]), np.array([1 / 5]), np.array([3 / 40, 9 / 40]), np.array([44 / 45, -56 / 15, 32 / 9]),
     np.array([19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]),
     np.array([9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]), _DP5_B[:6]),
    _DP5_B,
    _DP5_B - np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40]),
    5,
)
# Bogacki & Shampine 1989: order 3 with an order-2 estimate, three new stages per step.
_BS3_B = np.array([2 / 9, 1 / 3, 4 / 9, 0.0])
BOSH3 = Tableau(
    "bosh3",
    np.array([0.0, 1 / 2, 3 / 4, 1.0]),
    (np.array([]), np.array([1 / 2]), np.array([0.0, 3 / 4]), _BS3_B[:3]),
    _BS3_B,
    _BS3_B - np.array([7 / 24, 1 / 4, 1 / 3, 1 / 8]),
    3,
)


@dataclass(frozen=True)
class RosenbrockTableau:
    """A linearly implicit (Rosenbrock-W) pair with an embedded estimate, in the form without J products.

    Given as published, ``alpha`` (stage states), ``gamma`` (stage Jacobian terms, lower triangular with
    the constant diagonal ``gamma[i, i]``), ``b`` and ``b_hat``, the step is (Hairer & Wanner II, IV.7):
    with ``u = Gamma k``, (I / (h g) - J) u_i = f(t + a_i h, x + sum_j A_ij u_j) + sum_j (C_ij / h) u_j,
    x_new = x + sum_i m_i u_i, where A = alpha Gamma^-1, C = diag(1 / g) - Gamma^-1, m = b Gamma^-1.
    The derived arrays are computed here from the published ones. A W-method keeps its order for any
    matrix J, which is why the simulator may reuse a lagged Jacobian of the whole closed loop for
    several steps (:meth:`Simulator._jacobian`). The right-hand side must not depend on time
    between step boundaries (inputs here change only at breakpoints), so the time-derivative term
    is left out.
    """

    name: str
    alpha: np.ndarray
    gamma: np.ndarray
    b: np.ndarray
    b_hat: np.ndarray
    error_order: int  # order of the embedded solution + 1

    @property
    def g(self) -> float:
        return float(self.gamma[0, 0])

    @property
    def stage_a(self) -> np.ndarray:
        return np.tril(self.alpha @ np.linalg.inv(self.gamma), -1)

    @property
    def stage_c(self) -> np.ndarray:
        return np.tril(np.diag(1.0 / np.diag(self.gamma)) - np.linalg.inv(self.gamma), -1)

    @property
    def stage_times(self) -> np.ndarray:
        return self.alpha.sum(axis=1)

    @property
    def m(self) -> np.ndarray:
        return self.b @ np.linalg.inv(self.gamma)

    @property
    def e(self) -> np.ndarray:
        return (self.b - self.b_hat) @ np.linalg.inv(self.gamma)


# Rang & Angermann 2005 (BIT 45), ROS34PW2: 4 stages, order 3 as a W-method, embedded order 2, L-stable,
# stiffly accurate.
_G = 4.3586652150845900e-01
ROS34PW2 = RosenbrockTableau(
    "ros34pw2",
    np.array([[0.0, 0.0, 0.0, 0.0],
              [8.7173304301691801e-01, 0.0, 0.0, 0.0],
              [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
              [0.0, 0.0, 1.0, 0.0]]),
    np.array([[_G, 0.0, 0.0, 0.0],
              [-8.7173304301691801e-01, _G, 0.0, 0.0],
              [-9.0338057013044082e-01, 5.4180672388095326e-02, _G, 0.0],
              [2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01, _G]]),
    np.array([2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00, _G]),
    np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5, 2.1793326075422950e-01]),
    3,
)
#: The simulator's methods by ``sim.method`` name; ``auto`` (None) picks ros34pw2 for a diagram with a
#: stiff block (one that calls ``declare_stiff``: the compliant ground) and dopri5 otherwise.
TABLEAUS: dict[str, Tableau | RosenbrockTableau | None] = {t.name: t for t in (DOPRI5, BOSH3, ROS34PW2)}
TABLEAUS["auto"] = None


@dataclass
class SimulatorStats:
    """What the integrator did, for benchmarks and diagnostics."""

    steps: int = 0
    rejected: int = 0
    derivative_evals: int = 0
    jacobians: int = 0  # Rosenbrock: finite-difference Jacobians (x.size derivative evaluations each)
    events: list[tuple[float, str]] = field(default_factory=list)


class Simulator:
    """Integrates a diagram's continuous state with an adaptive embedded Runge-Kutta pair.

    ``method`` is ``"dopri5"`` (Dormand-Prince 5(4)), ``"bosh3"`` (Bogacki-Shampine 3(2):
    cheaper steps, for loose tolerances), ``"ros34pw2"`` (a linearly implicit Rosenbrock-W
    pair for stiff diagrams, with a lagged finite-difference Jacobian of the whole closed loop)
    or ``"auto"`` (the default: ros34pw2 when a block with state declares itself stiff, such as
    the compliant ground, dopri5 otherwise).

    Discrete updates and breakpoints are step boundaries (hit exactly); publish events
    (the logger) run at their exact times on the step's cubic Hermite interpolant, so
    they do not shorten the steps. Witness zero crossings are located on the same
    interpolant (Illinois regula falsi), the state is moved to the crossing, and the
    witness's handler runs there; a publish-only witness's handler runs at its crossing
    without ending the step there. A block may request a stop
    (``context.stop_requested``), which ends :meth:`advance_to`.
    """

    def __init__(
        self,
        diagram: Diagram,
        *,
        rtol: float = 1e-6,
        atol: float = 1e-8,
        max_step: float = 0.02,
        event_time_tol: float = 1e-9,
        method: str = "auto",
    ) -> None:
        if method not in TABLEAUS:
            raise ConfigError(f"unknown integration method '{method}', choose from {sorted(TABLEAUS)}")
        if method == "auto":
            method = "ros34pw2" if any(s.stiff and s.num_continuous_states for s in diagram.systems) else "dopri5"
        self.tableau = TABLEAUS[method]
        self._exponent = -1.0 / self.tableau.error_order
        self.diagram = diagram
        self.rtol, self.atol, self.max_step, self.event_time_tol = rtol, atol, max_step, event_time_tol
        self.contexts: dict[str, Context] = {s.name: s.create_context() for s in diagram.systems}
        n = diagram.num_continuous_states
        self.x = np.zeros(n)
        self._slices: list[tuple[System, Context, slice]] = []
        offset = 0
        for s in diagram.systems:
            ctx = self.contexts[s.name]
            sl = slice(offset, offset + s.num_continuous_states)
            self.x[sl] = ctx.x
            ctx.x = self.x[sl]  # the context's state is a view into the simulator's vector
            offset += s.num_continuous_states
            if s.num_continuous_states:
                self._slices.append((s, ctx, sl))
        # wire inputs: share the upstream output's buffer
        for s in diagram.systems:
            ctx = self.contexts[s.name]
            for port in s.input_ports:
                src = diagram.connections[port]
                ctx.inputs[port.index] = self.contexts[src.system.name].outputs[src.index]
        # evaluation plans, computed once
        stateful = [s for s, _, _ in self._slices]
        self._deriv_plan = self._plan(diagram.upstream_outputs(stateful))
        witness_systems = [s for s in diagram.systems if s.witnesses]
        self._witnesses = [(w, self.contexts[w.system.name]) for s in witness_systems for w in s.witnesses]
        # one entry per scalar witness: (group index, index in group)
        self._witness_index = [(g, i) for g, (w, _) in enumerate(self._witnesses) for i in range(len(w.names))]
        self._directions = [self._witnesses[g][0].direction for g, _ in self._witness_index]
        self._publish_only = [self._witnesses[g][0].publish_only for g, _ in self._witness_index]
        self._witness_plan = self._plan(diagram.upstream_outputs(witness_systems))
        self._all_plan = self._plan(diagram.output_order)
        self._periodic = [(e, self.contexts[e.system.name]) for s in diagram.systems for e in s.periodic_events]
        self._breakpoints = sorted({t for s in diagram.systems for t in s.breakpoints})
        self.time = 0.0
        self._h = 1e-3
        self._rosenbrock = isinstance(self.tableau, RosenbrockTableau)
        # the witnesses read the outputs the derivatives compute (ros34pw2 evaluates f at the accepted state last)
        witness_ports = {id(buf) for _, _, buf in self._witness_plan}
        self._witness_reuse = self._rosenbrock and witness_ports <= {id(buf) for _, _, buf in self._deriv_plan}
        self._k = np.zeros((len(self.tableau.b), n))  # the stages
        self._stage, self._err, self._scale = np.zeros(n), np.zeros(n), np.zeros(n)  # work arrays of a step
        # the step's end-point derivatives, for the Hermite interpolant (views of the stages for the ERK pairs)
        self._f0, self._f1 = self._k[0], self._k[-1]
        self._jac_valid = False  # Rosenbrock only: the Jacobian may be reused (lagged: computed at an earlier state)
        self._jac_age = 0  # accepted steps since it was computed
        self._jac_at_event = False  # the next one is computed at an event's state
        if self._rosenbrock:
            tab = self.tableau
            a, c = tab.stage_a, tab.stage_c
            self._ros = (tab.g, [a[i, :i] for i in range(len(a))], [c[i, :i] for i in range(len(c))], tab.stage_times,
                         tab.m, tab.e)
            self._f0, self._f1 = np.zeros(n), np.zeros(n)
            self._jac, self._w = np.zeros((n, n)), np.zeros((n, n))  # the Jacobian, the step matrix (LU in place)
            self._identity = np.eye(n)
        self._context_list = list(self.contexts.values())
        self._fsal_valid = False
        self.stats = SimulatorStats()
        self._next_periodic = [e.offset for e, _ in self._periodic]

    def _plan(self, ports: list[OutputPort]) -> list[tuple[Callable, Context, np.ndarray]]:
        plan = []
        for p in ports:
            ctx = self.contexts[p.system.name]
            plan.append((p.calc, ctx, ctx.outputs[p.index]))
        return plan

    # ------------------------------------------------------------------ evaluation
    def _set_time(self, t: float) -> None:
        for ctx in self._context_list:
            ctx.time = t

    def _derivatives(self, t: float, x: np.ndarray, out: np.ndarray) -> None:
        self.x[:] = x
        self._set_time(t)
        for calc, ctx, buf in self._deriv_plan:
            calc(ctx, buf)
        for system, ctx, sl in self._slices:
            system.calc_derivatives(ctx, out[sl])
        self.stats.derivative_evals += 1

    def _witness_values(self, t: float, x: np.ndarray, outputs_current: bool = False) -> np.ndarray:
        """The witness functions at (t, x). ``outputs_current``: the last derivative evaluation was at exactly
        this (t, x), so the outputs the witnesses read (the same upstream ports) are up to date already."""
        if not outputs_current:
            self.x[:] = x
            self._set_time(t)
            for calc, ctx, buf in self._witness_plan:
                calc(ctx, buf)
        if not self._witnesses:
            return np.zeros(0)
        return np.concatenate([np.atleast_1d(w.function(ctx)) for w, ctx in self._witnesses])

    def evaluate_all_outputs(self) -> None:
        """Bring every output up to date at the current time and state."""
        self._set_time(self.time)
        for calc, ctx, buf in self._all_plan:
            calc(ctx, buf)

    def initialize(self) -> None:
        """Run the periodic events due at the start time (e.g. the first log sample)."""
        self._run_due_periodic_events()

    # ------------------------------------------------------------------ stepping
    def _jacobian(self, t: float, x: np.ndarray) -> np.ndarray:
        """d(dx/dt)/dx of the whole diagram (feedback through feedthrough blocks included), by forward
        differences from the derivative at (t, x) (``self._f0``); reused until a step fails with it or an
        event changes the dynamics (a W-method keeps its order with any matrix, so a lagged one is fine).

        Why not the plant's analytic contact Jacobian alone: the stiffest closed-loop mode standing on the
        compliant ground (about -1200 1/s) comes from the controller's damping on the light foot, through
        the torque input, not from the plant's own state.
        """
        if not self._jac_valid:
            jac, column = self._jac, self._err
            for j in range(x.size):
                delta = 1.5e-8 * max(abs(x[j]), 1.0)
                self._stage[:] = x
                self._stage[j] += delta
                self._derivatives(t, self._stage, column)
                column -= self._f0
                jac[:, j] = column / delta
            self.stats.jacobians += 1
            self._jac_valid = True
            self._jac_age = JACOBIAN_MAX_AGE - 1 if self._jac_at_event else 0  # at an event: one step only
            self._jac_at_event = False
        return self._jac

    def _try_step_rosenbrock(self, t: float, x: np.ndarray, h: float, t_hi: float) -> tuple[np.ndarray, float]:
        """One trial Rosenbrock-W step (see :class:`RosenbrockTableau`): one LU of I / (h g) - J, one
        derivative per stage; on success also the derivative at the new state (the next step's first
        stage and the interpolant's end slope)."""
        g, a_rows, c_rows, times, m, e = self._ros
        k, f0 = self._k, self._f0
        if not self._fsal_valid:
            self._derivatives(t, x, f0)
        w = np.multiply(self._identity, 1.0 / (h * g), out=self._w)
        w -= self._jacobian(t, x)  # I / (h g) - J
        lu, piv, info = lapack.dgetrf(w, overwrite_a=1)
        if info:
            raise SimulationError(f"the Rosenbrock step matrix is singular at t = {t:.9g} s (h = {h:.3g} s)")
        stage, rhs = self._stage, self._err
        k[0] = lapack.dgetrs(lu, piv, f0)[0]
        for i in range(1, len(m)):
            np.dot(a_rows[i], k[:i], out=stage)
            stage += x
            self._derivatives(min(t + times[i] * h, t_hi), stage, rhs)
            rhs += np.dot(c_rows[i] * (1.0 / h), k[:i])
            k[i] = lapack.dgetrs(lu, piv, rhs)[0]
        x_new = x + m @ k
        if not x.size:
            return x_new, 0.0
        err = np.dot(e, k, out=self._err)
        # Shampine's filtered estimate, (I - h g J)^-1 err (Hairer & Wanner II, IV.8 (8.20)): unchanged where h J
        # is small, damped on the stiff ground-spring modes that the L-stable step damps anyway (fewer rejections)
        err = lapack.dgetrs(lu, piv, err, overwrite_b=1)[0]
        err *= 1.0 / (h * g)
        norm = self._error_norm(x, x_new, err)
        if norm <= 1.0:
            self._derivatives(t_hi, x_new, self._f1)
        return x_new, norm

    def _try_step(self, t: float, x: np.ndarray, h: float, t_hi: float) -> tuple[np.ndarray, float]:
        """One trial step from (t, x): the new state (a new array) and the scaled error norm.

        Stages are evaluated at times up to ``t_hi``: t + h, or just below it when the step ends
        on a breakpoint or discrete update, so that no stage sees the input of the next interval
        (a push that starts at t + h); the derivative at the end is then the interval's left limit.

        The pairs are FSAL: the last stage is at the new state (its row of ``a`` is ``b``), so the
        new state is that stage's, bit for bit, and the witness check and the next step's first
        stage that follow see exactly the state the last stage evaluated (their memos hit).
        """
        if self._rosenbrock:
            return self._try_step_rosenbrock(t, x, h, t_hi)
        k = self._k
        if not self._fsal_valid:
            self._derivatives(t, x, k[0])
        tab = self.tableau
        stage = self._stage
        for i in range(1, len(tab.c)):
            np.dot(tab.a[i], k[:i], out=stage)
            stage *= h
            stage += x
            self._derivatives(min(t + tab.c[i] * h, t_hi), stage, k[i])
        x_new = stage.copy()
        if not x.size:
            return x_new, 0.0
        err = self._err
        np.dot(tab.e, k, out=err)
        return x_new, h * self._error_norm(x, x_new, err)

    def _error_norm(self, x: np.ndarray, x_new: np.ndarray, err: np.ndarray) -> float:
        """RMS of ``err`` scaled by ``atol + rtol * max(|x|, |x_new|)`` (``err`` is overwritten)."""
        scale = self._scale
        np.abs(x, out=scale)
        np.maximum(scale, np.abs(x_new), out=scale)
        scale *= self.rtol
        scale += self.atol
        err /= scale
        return math.sqrt(float(err @ err) / x.size)

    def _next_stop(self, t_end: float) -> float:
        """Where the step must end: t_end, the next discrete update, the next breakpoint (not publishes)."""
        stop = t_end
        for (event, _), tp in zip(self._periodic, self._next_periodic, strict=True):
            if not event.publish_only:
                stop = min(stop, tp)
        for tb in self._breakpoints:
            if tb > self.time + 1e-12:
                stop = min(stop, tb)
                break
        return stop

    def advance_to(self, t_end: float) -> float:
        """Integrate until ``t_end`` or until a block requests a stop; return the time reached."""
        if t_end < self.time:
            raise ConfigError(f"cannot advance backwards: now {self.time}, asked {t_end}")
        x = self.x.copy()
        w_prev = self._witness_values(self.time, x)
        self._fsal_valid = self._jac_valid = False
        rejected_before = False
        while self.time < t_end - 1e-12 and not self._stop_requested():
            stop = self._next_stop(t_end)
            h = min(self._h, self.max_step, stop - self.time)
            at_stop = stop - (self.time + h) < 1e-12  # the step ends on a boundary where inputs may jump
            t_hi = math.nextafter(stop, -math.inf) if at_stop else self.time + h
            x_new, err = self._try_step(self.time, x, h, t_hi)
            if err > 1.0:
                self.stats.rejected += 1
                rejected_before = True
                self._fsal_valid = True  # the first stage is still the derivative at (t, x)
                self._h = h * max(0.2, 0.9 * err**self._exponent)
                continue
            t_new = self.time + h
            if stop - t_new < 1e-12:
                t_new = stop
            # Rosenbrock: the end-point derivative was just evaluated at (t_new, x_new) unless the step ends on a
            # boundary (its last evaluation was then just before it); its outputs serve the witnesses as they are
            w_new = self._witness_values(t_new, x_new, outputs_current=self._witness_reuse and not at_stop)
            crossings = self._crossings(w_prev, w_new, x, x_new, h)
            # the first crossing that acts cuts the step; the observers' crossings before it keep it
            first_acting = next((i for i, c in enumerate(crossings) if not self._publish_only[c[1]]), len(crossings))
            cut = crossings[first_acting] if first_acting < len(crossings) else None
            t_start, stopped = self.time, False
            for t_event, index, s in crossings[:first_acting]:
                self._publish_within(t_start, x, x_new, h, t_event)
                self._handle_crossing(index, t_event, self._hermite(x, x_new, h, s))
                if self._stop_requested():  # the run ends here: its last state is a step to the crossing
                    x, stopped = self._step_to(t_start, x, t_event), True
                    break
            if stopped:
                break
            self._publish_within(t_start, x, x_new, h, cut[0] if cut is not None else t_new)
            if cut is not None:
                t_event, index, s = cut
                x = self._handle_crossing(index, t_event, self._hermite(x, x_new, h, s))
                w_prev = self._witness_values(self.time, x)
                self._fsal_valid = False
                # Rosenbrock: the Jacobian from before the event serves the first step after it, then a fresh one
                # is taken there, off the event's kink (one per event, not one at the kink and one a step later)
                self._jac_age = JACOBIAN_MAX_AGE - 1
                self._jac_at_event = not self._jac_valid  # none to keep: the one taken at the kink serves one step
                self._h = max(h * 0.25, 1e-6)  # the dynamics just changed: restart cautiously
            else:
                x = x_new
                self.time = t_new
                self.x[:] = x
                self._f0[:] = self._f1
                self._fsal_valid = not at_stop  # at a boundary the last stage had the inputs before it
                if h < self.max_step:  # a step at max_step with an accepted error: the Jacobian serves well
                    self._jac_age += 1
                if self._jac_age >= JACOBIAN_MAX_AGE:
                    self._jac_valid = False
                w_prev = w_new
                self.stats.steps += 1
                factor = 5.0 if err == 0 else min(5.0, 0.9 * err**self._exponent)
                if self._rosenbrock and rejected_before:
                    factor = min(factor, 1.0)  # no growth right after a rejection (Hairer & Wanner II, IV.8)
                self._h = max(h * factor, 1e-7)
                rejected_before = False
            if self._run_due_periodic_events(updates_only=True):
                x = self.x.copy()
                w_prev = self._witness_values(self.time, x)
                self._fsal_valid = self._jac_valid = False
        self.x[:] = x
        return self.time

    def _step_to(self, t0: float, x0: np.ndarray, t1: float) -> np.ndarray:
        """The state at t1 by one step of the method from (t0, x0), whose derivative is still in ``_f0``.

        For the final state of a run stopped by an observer: the step's error is the method's,
        smaller than the cubic interpolant's between the ends of a long step (the energy of an
        uncontrolled robot falling through the air would otherwise drift by ~1e-6 of itself).
        """
        if t1 <= t0:
            return x0.copy()
        self._fsal_valid = True
        x1, _ = self._try_step(t0, x0, t1 - t0, t1)
        self.time = t1
        self.x[:] = x1
        return x1

    def _handle_crossing(self, index: int, t_event: float, x_event: np.ndarray) -> np.ndarray:
        """Move to a located crossing of scalar witness ``index``, run its handler, record it; the state after."""
        self.time = t_event
        self.x[:] = x_event
        group, member = self._witness_index[index]
        witness, ctx = self._witnesses[group]
        self._handle(witness, ctx, witness.names[member])
        self.stats.events.append((t_event, f"{witness.system.name}.{witness.names[member]}"))
        return self.x.copy()  # the handler may apply an impact map

    def _handle(self, witness: Witness, ctx: Context, name: str) -> None:
        """Run a witness handler at the current time until it stops asking to run again.

        A handler that changed state (an impact map, a mode) returns True to run again once
        the outputs reflect that change: feedthrough inputs such as a PD torque depend on it.
        """
        self.evaluate_all_outputs()
        for _ in range(MAX_HANDLER_CALLS):
            if not witness.handler(ctx, name):
                return
            self.evaluate_all_outputs()
        raise SimulationError(f"{witness.system.name}: the handler of witness '{name}' still asks to run again "
                              f"after {MAX_HANDLER_CALLS} calls at t = {self.time:.9g} s")

    def _publish_within(self, t0: float, x0: np.ndarray, x1: np.ndarray, h: float, t_last: float) -> None:
        """Run the publish events due in (t0, t_last] at states from the step's Hermite interpolant.

        Publishing only reads the diagram, so it needs no step boundary: the integrator's
        steps stay as long as accuracy allows, whatever the recording period. The instants of
        all events run in time order (block order at a shared instant), and the outputs are
        evaluated again before each callback: at a shared instant that re-evaluation finds the
        plant's memo holding the same state, and a block sampled at that instant (the sensors)
        is seen by the blocks after it (the logger).
        """
        due: list[tuple[float, int]] = []
        for i, (event, _) in enumerate(self._periodic):
            if not event.publish_only:
                continue
            while self._next_periodic[i] <= t_last + 1e-12:
                tp = self._next_periodic[i]
                due.append((tp, i))
                k = round((tp - event.offset) / event.period) + 1
                self._next_periodic[i] = event.offset + k * event.period
        due.sort()
        t_state = math.nan
        for tp, i in due:
            if tp != t_state:
                self.x[:] = self._hermite(x0, x1, h, (tp - t0) / h)
                self._set_time(tp)
                t_state = tp
            for calc, c, buf in self._all_plan:
                calc(c, buf)
            event, ctx = self._periodic[i]
            event.callback(ctx)
        self.x[:] = x1

    def _hermite(self, x0: np.ndarray, x1: np.ndarray, h: float, s: float) -> np.ndarray:
        """Cubic Hermite interpolant of the step just taken, at fraction s of it."""
        f0, f1 = self._f0, self._f1
        h00 = 2 * s**3 - 3 * s**2 + 1
        h10 = s**3 - 2 * s**2 + s
        h01 = -2 * s**3 + 3 * s**2
        h11 = s**3 - s**2
        return h00 * x0 + (h10 * h) * f0 + h01 * x1 + (h11 * h) * f1

    def _stop_requested(self) -> bool:
        return any(ctx.stop_requested for ctx in self.contexts.values())

    def _run_due_periodic_events(self, updates_only: bool = False) -> bool:
        """Run the events due now; True if one of them may have changed the dynamics."""
        ran = False
        changed = False
        for i, (event, ctx) in enumerate(self._periodic):
            if updates_only and event.publish_only:
                continue
            if self._next_periodic[i] <= self.time + 1e-12:
                if not ran:
                    self.evaluate_all_outputs()
                event.callback(ctx)
                ran = True
                changed = changed or not event.publish_only
                k = round((self._next_periodic[i] - event.offset) / event.period) + 1
                self._next_periodic[i] = event.offset + k * event.period
        return changed

    def _crossings(
        self, w0: np.ndarray, w1: np.ndarray, x0: np.ndarray, x1: np.ndarray, h: float
    ) -> list[tuple[float, int, float]]:
        """The witness zero crossings of the step just taken, earliest first: (time, scalar witness index,
        fraction of the step), each located on the Hermite interpolant."""
        if not w0.size or (w0 * w1).min() > 0.0:
            return []  # no witness changed sign: the common case, one vector operation
        ends = zip(w0.tolist(), w1.tolist(), self._directions, strict=True)
        candidates = [i for i, (a, b, direction) in enumerate(ends)
                      if (direction <= 0 and a > 0.0 and b <= 0.0) or (direction >= 0 and a < 0.0 and b >= 0.0)]
        t0 = self.time

        def state_at(s: float) -> np.ndarray:
            return self._hermite(x0, x1, h, s)

        located = []
        for i in candidates:
            s = self._locate(i, w0[i], w1[i], t0, h, state_at)
            located.append((t0 + s * h, i, s))
        return sorted(located)

    def _locate(self, i: int, f_lo: float, f_hi: float, t0: float, h: float,
                state_at: Callable[[float], np.ndarray]) -> float:
        """Fraction of the step where witness ``i`` first crosses zero: the bracket's far end, within event_time_tol.

        The Illinois variant of regula falsi on the interpolant (superlinear on a smooth witness:
        a handful of evaluations instead of bisection's ~25), with a bisection step whenever an
        iteration fails to halve the bracket, so it never converges slower than bisection. The
        bracket [lo, hi] keeps lo on the witness's side before the crossing and hi at or past it.
        """
        lo, hi, f_lo, f_hi = 0.0, 1.0, float(f_lo), float(f_hi)
        sign_lo = math.copysign(1.0, f_lo)
        bisect, last = False, 0  # last: the end moved by the previous iteration (-1 lo, +1 hi)
        while (hi - lo) * h > self.event_time_tol:
            width = hi - lo
            if bisect or f_lo == f_hi:
                mid = 0.5 * (lo + hi)
            else:  # the secant's zero, kept off the bracket's ends
                mid = lo + width * min(max(f_lo / (f_lo - f_hi), 0.01), 0.99)
            value = float(self._witness_values(t0 + mid * h, state_at(mid))[i])
            if value * sign_lo > 0.0:
                if last == -1:
                    f_hi *= 0.5  # Illinois: the same end moved twice, so weight the other end down
                lo, f_lo, last = mid, value, -1
            else:
                if last == 1:
                    f_lo *= 0.5
                hi, f_hi, last = mid, value, 1
            bisect = not bisect and (hi - lo) > 0.5 * width
        return hi
