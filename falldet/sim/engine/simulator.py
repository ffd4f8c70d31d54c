"""The simulator: adaptive integration of a built diagram, with breakpoints hit exactly, publish
events on the step interpolant, and witness zero crossings located in time and handled there (events).

The methods' steps are :mod:`falldet.sim.engine.steppers`; the crossing search is :mod:`falldet.sim.engine.crossings`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from falldet.errors import ConfigError, SimulationError
from falldet.sim.engine.crossings import Crossing, CrossingSearch
from falldet.sim.engine.framework import Context, Diagram, OutputPort, System, Witness
from falldet.sim.engine.steppers import TABLEAUS, make_stepper

#: Below this step size (s) a rejected step ends the run with a SimulationError instead of shrinking for ever.
MIN_STEP = 1e-12

__all__ = ["MAX_HANDLER_CALLS", "Simulator", "SimulatorStats"]

#: How many times a witness handler may be called at one event (it asks to run again by returning True).
MAX_HANDLER_CALLS = 5


@dataclass
class SimulatorStats:
    """What the integrator did, for benchmarks and diagnostics."""

    steps: int = 0
    rejected: int = 0
    derivative_evals: int = 0
    jacobians: int = 0  # Rosenbrock: finite-difference Jacobians (x.size derivative evaluations each)
    events: list[tuple[float, str]] = field(default_factory=list)


class Simulator:
    """Integrates a diagram's continuous state with an adaptive embedded pair (explicit Runge-Kutta or Rosenbrock-W).

    ``method`` is ``"dopri5"`` (Dormand-Prince 5(4)), ``"bosh3"`` (Bogacki-Shampine 3(2):
    cheaper steps, for loose tolerances), ``"ros34pw2"`` (a linearly implicit Rosenbrock-W
    pair for stiff diagrams, with a lagged finite-difference Jacobian of the whole closed loop)
    or ``"auto"`` (the default: ros34pw2 when a block with state declares itself stiff, such as
    the compliant ground, dopri5 otherwise). ``stepper`` takes the method's trial steps and
    keeps what it reuses between them; the step-size control here is the same for every method.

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
        self.diagram = diagram
        self.rtol, self.atol, self.max_step, self.event_time_tol = rtol, atol, max_step, event_time_tol
        self.contexts: dict[str, Context] = {s.name: s.create_context() for s in diagram.systems}
        self._context_list = list(self.contexts.values())
        self.x = np.zeros(diagram.num_continuous_states)
        self._slices = self._share_state()
        self._wire_inputs()
        # evaluation plans, computed once
        self._deriv_plan = self._plan(diagram.upstream_outputs([s for s, _, _ in self._slices]))
        witness_systems = [s for s in diagram.systems if s.witnesses]
        self._witnesses = [(w, self.contexts[w.system.name]) for s in witness_systems for w in s.witnesses]
        # one entry per scalar witness: (group index, index in group)
        self._witness_index = [(g, i) for g, (w, _) in enumerate(self._witnesses) for i in range(len(w.names))]
        self._witness_plan = self._plan(diagram.upstream_outputs(witness_systems))
        self._all_plan = self._plan(diagram.output_order)
        self._periodic = [(e, self.contexts[e.system.name]) for s in diagram.systems for e in s.periodic_events]
        self._next_periodic = [e.offset for e, _ in self._periodic]
        self._breakpoints = sorted({t for s in diagram.systems for t in s.breakpoints})
        self.time = 0.0
        self._h = 1e-3
        self.stats = SimulatorStats()
        self.stepper = make_stepper(TABLEAUS[method], self.x.size, self._derivatives, rtol=rtol, atol=atol,
                                    max_step=max_step, count_jacobian=self._count_jacobian)
        # the witnesses read the outputs the derivatives compute (ros34pw2 evaluates f at the accepted state last)
        witness_ports = {id(buf) for _, _, buf in self._witness_plan}
        self._witness_reuse = (self.stepper.end_outputs_current
                               and witness_ports <= {id(buf) for _, _, buf in self._deriv_plan})
        self._search = CrossingSearch(
            self._witness_values, self.stepper.interpolate,
            [self._witnesses[g][0].direction for g, _ in self._witness_index],
            [self._witnesses[g][0].publish_only for g, _ in self._witness_index], event_time_tol)

    def _share_state(self) -> list[tuple[System, Context, slice]]:
        """Make each context's state a view into the simulator's vector; the blocks with state and their slices."""
        slices, offset = [], 0
        for s in self.diagram.systems:
            ctx = self.contexts[s.name]
            sl = slice(offset, offset + s.num_continuous_states)
            self.x[sl] = ctx.x
            ctx.x = self.x[sl]  # the context's state is a view into the simulator's vector
            offset += s.num_continuous_states
            if s.num_continuous_states:
                slices.append((s, ctx, sl))
        return slices

    def _wire_inputs(self) -> None:
        """Each input shares the upstream output's buffer."""
        for s in self.diagram.systems:
            ctx = self.contexts[s.name]
            for port in s.input_ports:
                src = self.diagram.connections[port]
                ctx.inputs[port.index] = self.contexts[src.system.name].outputs[src.index]

    def _count_jacobian(self) -> None:
        self.stats.jacobians += 1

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
        stepper = self.stepper
        x = self.x.copy()
        w_prev = self._witness_values(self.time, x)
        stepper.restart()
        rejected_before = False
        while self.time < t_end - 1e-12 and not self._stop_requested():
            t = self.time
            stop = self._next_stop(t_end)
            h = min(self._h, self.max_step, stop - t)
            at_stop = stop - (t + h) < 1e-12  # the step ends on a boundary where inputs may jump
            t_hi = math.nextafter(stop, -math.inf) if at_stop else t + h
            x_new, err = stepper.try_step(t, x, h, t_hi)
            if not err <= 1.0:  # a NaN error (a step that overflowed) is rejected too
                self._reject(t, x, h, err)
                rejected_before = True
                continue
            t_new = t + h
            if stop - t_new < 1e-12:
                t_new = stop
            # ros34pw2: the end-point derivative was just evaluated at (t_new, x_new) unless the step ends on a
            # boundary (its last evaluation was then just before it); its outputs serve the witnesses as they are
            w_new = self._witness_values(t_new, x_new, outputs_current=self._witness_reuse and not at_stop)
            crossings = self._search.find(w_prev, w_new, t, h, x, x_new)
            cut = None
            if crossings:  # the first crossing that acts cuts the step; the observers' crossings before it keep it
                observed, cut = self._search.first_acting(crossings)
                x_stop = self._observe(observed, t, x, x_new, h)
                if x_stop is not None:
                    x = x_stop
                    break
            self._publish_within(t, x, x_new, h, cut[0] if cut is not None else t_new)
            if cut is not None:
                x = self._cut_at(cut, x, x_new, h)
                w_prev = self._witness_values(self.time, x)
            else:
                x, w_prev, self.time = x_new, w_new, t_new
                self.x[:] = x
                stepper.step_accepted(h, at_stop)
                self.stats.steps += 1
                factor = 5.0 if err == 0 else min(5.0, 0.9 * err**stepper.error_exponent)
                if rejected_before:
                    factor = min(factor, stepper.max_growth_after_rejection)
                self._h = max(h * factor, 1e-7)
                rejected_before = False
            if self._run_due_periodic_events(updates_only=True):
                x = self.x.copy()
                w_prev = self._witness_values(self.time, x)
                stepper.restart()
        self.x[:] = x
        return self.time

    def _reject(self, t: float, x: np.ndarray, h: float, err: float) -> None:
        """A trial step too long (or non-finite): shrink h; a SimulationError when it cannot shrink further."""
        self.stats.rejected += 1
        self.stepper.step_rejected()
        self._h = h * (0.2 if math.isnan(err) else max(0.2, 0.9 * err**self.stepper.error_exponent))
        if self._h < MIN_STEP:
            self.x[:] = x  # the run ends at the last accepted state, not a trial stage's
            raise SimulationError(f"the step size fell below {MIN_STEP:g} s at t = {t:.9g} s (last error norm "
                                  f"{err:.3g}): the dynamics are too stiff or singular there")

    def _observe(self, observed: list[Crossing], t0: float, x0: np.ndarray, x1: np.ndarray,
                 h: float) -> np.ndarray | None:
        """Run the handlers of the observers' crossings in the step from (t0, x0) to x1, each at its crossing
        after the publishes before it; the run's final state if one requested a stop, else None."""
        for t_event, index, s in observed:
            self._publish_within(t0, x0, x1, h, t_event)
            self._handle_crossing(index, t_event, self.stepper.interpolate(x0, x1, h, s))
            if self._stop_requested():  # the run ends here: its last state is a step to the crossing
                return self._step_to(t0, x0, t_event)
        return None

    def _cut_at(self, cut: Crossing, x0: np.ndarray, x1: np.ndarray, h: float) -> np.ndarray:
        """End the step from x0 to x1 at an acting crossing: move there, run its handler; the state after it."""
        t_event, index, s = cut
        x = self._handle_crossing(index, t_event, self.stepper.interpolate(x0, x1, h, s))
        self.stepper.event_handled()
        self._h = max(h * 0.25, 1e-6)  # the dynamics just changed: restart cautiously
        return x

    def _step_to(self, t0: float, x0: np.ndarray, t1: float) -> np.ndarray:
        """The state at t1 by one step of the method from (t0, x0), the start of the last trial step.

        For the final state of a run stopped by an observer: the step's error is the method's,
        smaller than the cubic interpolant's between the ends of a long step (the energy of an
        uncontrolled robot falling through the air would otherwise drift by ~1e-6 of itself).
        """
        if t1 <= t0:
            return x0.copy()
        x1, _ = self.stepper.retry(t0, x0, t1 - t0, t1)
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
                self.x[:] = self.stepper.interpolate(x0, x1, h, (tp - t0) / h)
                self._set_time(tp)
                t_state = tp
            for calc, c, buf in self._all_plan:
                calc(c, buf)
            event, ctx = self._periodic[i]
            event.callback(ctx)
        self.x[:] = x1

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
