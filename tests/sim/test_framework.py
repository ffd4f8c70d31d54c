"""The block-diagram framework on small blocks with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from falldet.errors import DiagramError, SimulationError
from falldet.sim import Context, DiagramBuilder, Simulator, System


class Constant(System):
    def __init__(self, value: np.ndarray, name: str = "constant") -> None:
        super().__init__(name)
        self.value = np.asarray(value, dtype=float)
        self.declare_output_port("y", self.value.size, self._calc, feedthrough=False)

    def _calc(self, ctx: Context, out: np.ndarray) -> None:
        out[:] = self.value


class Gain(System):
    def __init__(self, k: float, size: int = 1, name: str = "gain") -> None:
        super().__init__(name)
        self.k = k
        self.declare_input_port("u", size)
        self.declare_output_port("y", size, lambda ctx, out: np.multiply(ctx.inputs[0], self.k, out=out))


class Oscillator(System):
    """x'' = -w^2 x + u; output x (no feedthrough); a witness on x falling through zero."""

    def __init__(self, w: float, name: str = "osc") -> None:
        super().__init__(name)
        self.w = w
        self.declare_input_port("u", 1)
        self.declare_continuous_state(2)
        self.declare_output_port("x", 1, lambda ctx, out: out.__setitem__(0, ctx.x[0]), feedthrough=False)
        self.declare_witnesses(("x_zero",), lambda ctx: ctx.x[:1].copy(), self._on_zero)

    def initial_continuous_state(self) -> np.ndarray:
        return np.array([1.0, 0.0])

    def initial_discrete_state(self) -> list[float]:
        return []

    def _on_zero(self, ctx: Context, name: str) -> None:
        ctx.discrete.append(ctx.time)
        if len(ctx.discrete) == 2:
            ctx.stop_requested = True

    def calc_derivatives(self, ctx: Context, out: np.ndarray) -> None:
        out[0] = ctx.x[1]
        out[1] = -self.w**2 * ctx.x[0] + ctx.inputs[0][0]


def test_block_alone_with_fixed_input() -> None:
    gain = Gain(3.0, size=2)
    ctx = gain.create_context()
    ctx.fix_input("u", [1.0, -2.0])
    np.testing.assert_allclose(ctx.eval_output("y"), [3.0, -6.0])
    with pytest.raises(DiagramError, match="expects size 2"):
        ctx.fix_input("u", [1.0])


def test_each_context_has_its_own_scratch_and_reads_inputs_by_port() -> None:
    """One block, two contexts: the memo in each context's scratch serves that context only."""

    class Square(System):
        def __init__(self) -> None:
            super().__init__("square")
            self.offset = self.declare_input_port("offset", 1)
            self.u = self.declare_input_port("u", 1)
            self.declare_output_port("y", 1, self._calc)

        def create_scratch(self) -> dict:
            return {"key": None, "value": 0.0, "solves": 0}

        def _calc(self, ctx: Context, out: np.ndarray) -> None:
            memo, u = ctx.scratch, float(self.u.value(ctx)[0])
            if memo["key"] != u:
                memo["key"], memo["value"], memo["solves"] = u, u * u, memo["solves"] + 1
            out[0] = memo["value"] + self.offset.value(ctx)[0]

    block = Square()
    a, b = block.create_context(), block.create_context()
    a.fix_input("u", 2.0)
    b.fix_input("u", 3.0)
    b.fix_input("offset", 1.0)
    assert [a.eval_output("y")[0], b.eval_output("y")[0], a.eval_output("y")[0]] == [4.0, 10.0, 4.0]
    assert (a.scratch["solves"], b.scratch["solves"]) == (1, 1)
    assert block.u.value(b) is b.inputs[1]


def test_size_mismatch_double_wiring_and_unconnected() -> None:
    b = DiagramBuilder()
    c = b.add(Constant(np.zeros(2)))
    g = b.add(Gain(1.0, size=1))
    with pytest.raises(DiagramError, match=r"size mismatch: constant.y\[2\] has size 2 but gain.u\[1\] has size 1"):
        b.connect(c.output_port("y"), g.input_port("u"))
    with pytest.raises(DiagramError, match="input gain.u.* is not connected"):
        b.build()
    c1 = b.add(Constant(np.zeros(1), name="c1"))
    b.connect(c1.output_port("y"), g.input_port("u"))
    with pytest.raises(DiagramError, match="already connected"):
        b.connect(c1.output_port("y"), g.input_port("u"))
    with pytest.raises(DiagramError, match="already in the diagram"):
        b.add(Gain(1.0))


def test_algebraic_loop_is_rejected_but_state_breaks_it() -> None:
    b = DiagramBuilder()
    g1, g2 = b.add(Gain(1.0, name="g1")), b.add(Gain(1.0, name="g2"))
    b.connect(g1.output_port("y"), g2.input_port("u"))
    b.connect(g2.output_port("y"), g1.input_port("u"))
    with pytest.raises(DiagramError, match="algebraic loop: .*g1.y.*g2.y"):
        b.build()
    # the same loop through a block whose output depends only on its state is fine
    b = DiagramBuilder()
    osc, g = b.add(Oscillator(1.0)), b.add(Gain(0.0))
    b.connect(osc.output_port("x"), g.input_port("u"))
    b.connect(g.output_port("y"), osc.input_port("u"))
    b.build()


@pytest.mark.parametrize("method", ["dopri5", "bosh3"])
def test_integration_accuracy_and_event_location(method: str) -> None:
    """A harmonic oscillator: x(t) = cos(w t); zero crossings at pi/(2w) and 5 pi/(2w)... falling ones only."""
    w = 2.0
    b = DiagramBuilder()
    osc, g = b.add(Oscillator(w)), b.add(Gain(0.0))
    b.connect(osc.output_port("x"), g.input_port("u"))
    b.connect(g.output_port("y"), osc.input_port("u"))
    sim = Simulator(b.build(), rtol=1e-9, atol=1e-12, max_step=0.05, method=method)
    sim.initialize()
    sim.advance_to(2.0)
    assert sim.x[0] == pytest.approx(math.cos(w * 2.0), abs=1e-7)
    t_stop = sim.advance_to(100.0)
    crossings = sim.contexts["osc"].discrete
    # falling zero crossings of cos(2t): t = pi/4 + k pi
    assert crossings == pytest.approx([math.pi / 4, math.pi / 4 + math.pi], abs=1e-7)
    assert t_stop == pytest.approx(crossings[-1])  # stopped at the event, not at a step end


def test_periodic_events_hit_exact_times() -> None:
    class Recorder(System):
        def __init__(self) -> None:
            super().__init__("rec")
            self.declare_input_port("u", 1)
            self.declare_periodic_event(0.03, lambda ctx: ctx.discrete.append((ctx.time, ctx.inputs[0][0])))

        def initial_discrete_state(self):
            return []

    b = DiagramBuilder()
    osc, g, rec = b.add(Oscillator(1.0)), b.add(Gain(0.0)), b.add(Recorder())
    b.connect(osc.output_port("x"), g.input_port("u"))
    b.connect(g.output_port("y"), osc.input_port("u"))
    b.connect(osc.output_port("x"), rec.input_port("u"))
    sim = Simulator(b.build(), rtol=1e-10, atol=1e-12)
    sim.initialize()
    sim.advance_to(0.3)
    times = [t for t, _ in sim.contexts["rec"].discrete]
    np.testing.assert_allclose(times, np.arange(11) * 0.03, atol=1e-12)
    values = [x for _, x in sim.contexts["rec"].discrete]
    np.testing.assert_allclose(values, np.cos(np.arange(11) * 0.03), atol=1e-8)


def test_discrete_update_holds_its_value_between_samples() -> None:
    """A zero-order hold updated every 0.1 s drives x' = u: x grows in a staircase of slopes."""

    class Hold(System):
        def __init__(self) -> None:
            super().__init__("hold")
            self.declare_input_port("t_in", 1)
            self.declare_output_port("u", 1, lambda ctx, out: out.__setitem__(0, ctx.discrete[0]), feedthrough=False)
            self.declare_periodic_event(0.1, self._sample, publish_only=False)

        def initial_discrete_state(self):
            return [0.0]

        def _sample(self, ctx: Context) -> None:
            ctx.discrete[0] = ctx.time  # hold the sampling time as the input

    class Integrator(System):
        def __init__(self) -> None:
            super().__init__("integrator")
            self.declare_input_port("u", 1)
            self.declare_continuous_state(1)
            self.declare_output_port("x", 1, lambda ctx, out: out.__setitem__(0, ctx.x[0]), feedthrough=False)

        def calc_derivatives(self, ctx: Context, out: np.ndarray) -> None:
            out[0] = ctx.inputs[0][0]

    b = DiagramBuilder()
    hold, integ = b.add(Hold()), b.add(Integrator())
    b.connect(hold.output_port("u"), integ.input_port("u"))
    b.connect(integ.output_port("x"), hold.input_port("t_in"))
    sim = Simulator(b.build(), max_step=1.0)
    sim.initialize()
    sim.advance_to(0.55)
    # x(0.55) = sum over held intervals of t_k * dt: 0*0.1 + 0.1*0.1 + 0.2*0.1 + 0.3*0.1 + 0.4*0.1 + 0.5*0.05
    assert sim.x[0] == pytest.approx(0.01 + 0.02 + 0.03 + 0.04 + 0.025, abs=1e-12)


def test_a_handler_that_never_settles_is_an_error() -> None:
    """A handler still asking to run again after the cap raises, naming the block, the witness and the time."""

    class Restless(Oscillator):
        def _on_zero(self, ctx: Context, name: str) -> bool:
            return True

    b = DiagramBuilder()
    osc, g = b.add(Restless(1.0)), b.add(Gain(0.0))
    b.connect(osc.output_port("x"), g.input_port("u"))
    b.connect(g.output_port("y"), osc.input_port("u"))
    sim = Simulator(b.build(), rtol=1e-9, atol=1e-12)
    with pytest.raises(SimulationError, match=r"osc: the handler of witness 'x_zero' .* 5 calls at t = 1\.5707963"):
        sim.advance_to(3.0)


class Observer(System):
    """Watches an input cross ``level`` downwards with a publish-only witness; records the times and
    requests a stop at the ``stop_after``-th crossing (never if None)."""

    def __init__(self, level: float, stop_after: int | None = None) -> None:
        super().__init__("observer")
        self.level, self.stop_after = level, stop_after
        self.declare_input_port("x", 1)
        self.declare_witnesses(("level",), lambda ctx: ctx.inputs[0] - self.level, self._on_level, publish_only=True)

    def initial_discrete_state(self) -> list[float]:
        return []

    def _on_level(self, ctx: Context, name: str) -> None:
        ctx.discrete.append(ctx.time)
        if len(ctx.discrete) == self.stop_after:
            ctx.stop_requested = True


def _observed_oscillator(observer: Observer | None, method: str, w: float) -> Simulator:
    """x'' = -w^2 x from x = 1 (no witness of its own), watched by ``observer``."""
    b = DiagramBuilder()
    osc, g = b.add(Oscillator(w)), b.add(Gain(0.0))
    osc.witnesses.clear()
    b.connect(osc.output_port("x"), g.input_port("u"))
    b.connect(g.output_port("y"), osc.input_port("u"))
    if observer is not None:
        b.add(observer)
        b.connect(osc.output_port("x"), observer.input_port("x"))
    return Simulator(b.build(), rtol=1e-8, atol=1e-10, max_step=0.5, method=method)


@pytest.mark.parametrize("method", ["dopri5", "ros34pw2"])
def test_a_publish_only_witness_leaves_the_steps_alone(method: str) -> None:
    """An observer's crossings are located (cos(w t) = level: t = (acos(level) + 2 pi k) / w) without
    cutting a step: the integration is the same, step for step and bit for bit, as without it."""
    w, level = 2.0, 0.3
    alone, watched = _observed_oscillator(None, method, w), _observed_oscillator(Observer(level), method, w)
    for sim in (alone, watched):
        sim.initialize()
        sim.advance_to(10.0)
    np.testing.assert_array_equal(watched.x, alone.x)
    assert (watched.stats.steps, watched.stats.rejected) == (alone.stats.steps, alone.stats.rejected)
    expected = [(math.acos(level) + 2 * math.pi * k) / w for k in range(3)]  # the 4th is at 10.06 s
    assert watched.contexts["observer"].discrete == pytest.approx(expected, abs=1e-7)
    assert [name for _, name in watched.stats.events] == ["observer.level"] * 3


@pytest.mark.parametrize("method", ["dopri5", "ros34pw2"])
def test_a_stop_from_a_publish_only_witness_ends_the_run_on_its_crossing(method: str) -> None:
    """The run ends at the second crossing, with the exact solution's state there (a step to it, not the
    interpolant), and later advances stay there."""
    w, level = 2.0, 0.3
    sim = _observed_oscillator(Observer(level, stop_after=2), method, w)
    sim.initialize()
    t_stop = sim.advance_to(10.0)
    t_cross = (math.acos(level) + 2 * math.pi) / w
    assert t_stop == pytest.approx(t_cross, abs=1e-7)
    np.testing.assert_allclose(sim.x, [math.cos(w * t_stop), -w * math.sin(w * t_stop)], atol=1e-6)
    assert sim.advance_to(12.0) == t_stop


@pytest.mark.parametrize("method", ["dopri5", "ros34pw2"])
def test_dynamics_that_turn_non_finite_end_the_run_with_a_clear_error(method: str) -> None:
    """A NaN error norm is a rejection, never an accepted step (it used to be: the run went on in NaN), and a
    step that cannot shrink further raises, naming the time; the state reached stays finite."""

    class Breaking(Oscillator):
        def calc_derivatives(self, ctx: Context, out: np.ndarray) -> None:
            super().calc_derivatives(ctx, out)
            if ctx.time > 1.0:
                out[1] = math.nan

    b = DiagramBuilder()
    osc, g = b.add(Breaking(1.0)), b.add(Gain(0.0))
    b.connect(osc.output_port("x"), g.input_port("u"))
    b.connect(g.output_port("y"), osc.input_port("u"))
    sim = Simulator(b.build(), method=method)
    with pytest.raises(SimulationError, match=r"step size fell below 1e-12 s at t = 1(\.0+\d*)? s"):
        sim.advance_to(3.0)
    assert np.isfinite(sim.x).all() and sim.time <= 1.0
