"""A small Drake-style systems framework: blocks with named, sized ports, a context
that holds all of a block's mutable state, and a diagram builder that checks the wiring.
The simulator that advances a built diagram is :mod:`falldet.sim.engine.simulator`.

Blocks declare their ports, state sizes, periodic events and witness functions in
their constructor and are otherwise stateless (Drake's rule): everything a block changes
while it runs lives in a :class:`Context`, so one block instance can serve several
diagrams or simulators at once, and a block can be tested alone by fixing its inputs in
a context and evaluating an output. A context holds

- ``x`` (continuous state) and ``discrete`` (what events update): the state proper;
- ``inputs`` and ``outputs``: the port values;
- ``scratch``: the block's per-context cache and work space (a memo, work arrays, a
  Pinocchio ``Data``), made by :meth:`System.create_scratch`. Scratch is never state:
  its content is a function of (time, state, inputs), so dropping it changes no result.

Blocks read an input through its port handle (``self.u_port.value(context)``), not by
position. Witnesses are named: a handler receives the name of the witness that fired.
The builder sorts the output computations once; the simulator reuses preallocated
arrays, so the integration hot path runs no dictionary look-ups and allocates little.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from falldet.errors import DiagramError


# --------------------------------------------------------------------------- ports
@dataclass(eq=False)
class InputPort:
    """A named, sized input of a block."""

    system: System
    name: str
    size: int
    index: int

    def value(self, context: Context) -> np.ndarray:
        """This input's value in ``context`` (a context of this port's block)."""
        return context.inputs[self.index]

    def __repr__(self) -> str:
        return f"{self.system.name}.{self.name}[{self.size}]"


@dataclass(eq=False)
class OutputPort:
    """A named, sized output; ``calc(context, out)`` writes its value into ``out``.

    ``feedthrough`` says whether the value depends on the block's inputs (it then has
    to be computed after them); outputs that depend only on time and state do not.
    """

    system: System
    name: str
    size: int
    index: int
    calc: Callable[[Context, np.ndarray], None]
    feedthrough: bool

    def __repr__(self) -> str:
        return f"{self.system.name}.{self.name}[{self.size}]"


@dataclass(eq=False)
class Witness:
    """Scalar functions of the context whose zero crossings are events.

    ``function(context)`` returns one value per name (a group is evaluated in one call,
    so a block can share work between them). ``direction`` is +1 (rising through
    zero), -1 (falling) or 0 (either). ``handler(context, name)`` runs at the crossing
    of the witness ``name`` and may change discrete and continuous state (an impact map);
    if it returns True, the simulator brings every output up to date and calls it again
    at the same time with the same name, so a decision that depends on inputs computed
    from the new state (a mode chosen with the PD torque after an impact) is made with
    those inputs. A handler still asking to run again after
    :data:`falldet.sim.engine.simulator.MAX_HANDLER_CALLS` calls is an error
    (:class:`~falldet.errors.SimulationError`), not a silent stop.

    ``publish_only``: the handler only records (and may request a stop); it changes no
    state the dynamics read. The simulator then runs it at the located crossing on the
    step's interpolant without cutting the step there, so an observer such as the fall
    monitor does not change the integrator's steps; a stop it requests ends the run at
    the crossing.
    """

    system: System
    names: tuple[str, ...]
    function: Callable[[Context], np.ndarray]
    handler: Callable[[Context, str], bool | None]
    direction: int = -1
    publish_only: bool = False


@dataclass(eq=False)
class PeriodicEvent:
    """A callback run at ``offset + k * period``: a discrete update or a publish."""

    system: System
    period: float
    offset: float
    callback: Callable[[Context], None]
    publish_only: bool = True


# --------------------------------------------------------------------------- context
class Context:
    """The mutable part of one block: time, continuous and discrete state, inputs, outputs, scratch.

    ``x`` is a view into the simulator's state vector; ``inputs[i]`` is the very array
    the connected output writes into (or a fixed value in a stand-alone test);
    ``scratch`` is the block's own cache and work space (see :meth:`System.create_scratch`).
    """

    __slots__ = ("system", "time", "x", "discrete", "inputs", "outputs", "scratch", "stop_requested")

    def __init__(self, system: System) -> None:
        self.system = system
        self.scratch = system.create_scratch()
        self.time = 0.0
        self.x = np.array(system.initial_continuous_state(), dtype=float)
        self.discrete = system.initial_discrete_state()
        self.inputs: list[np.ndarray] = [np.zeros(p.size) for p in system.input_ports]
        self.outputs: list[np.ndarray] = [np.zeros(p.size) for p in system.output_ports]
        self.stop_requested = False

    def fix_input(self, port: int | str, value: np.ndarray | float) -> None:
        """Fix an input to a constant (for testing a block alone)."""
        index = self.system.input_port(port).index if isinstance(port, str) else port
        value = np.atleast_1d(np.asarray(value, dtype=float))
        expected = self.system.input_ports[index].size
        if value.shape != (expected,):
            raise DiagramError(f"input {self.system.input_ports[index]!r} expects size {expected}, got {value.shape}")
        self.inputs[index][:] = value

    def eval_output(self, port: int | str) -> np.ndarray:
        """Compute and return one output from the current context."""
        out_port = self.system.output_port(port) if isinstance(port, str) else self.system.output_ports[port]
        out_port.calc(self, self.outputs[out_port.index])
        return self.outputs[out_port.index]


# --------------------------------------------------------------------------- system
class System:
    """Base class for blocks. Subclasses declare everything in ``__init__``."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.input_ports: list[InputPort] = []
        self.output_ports: list[OutputPort] = []
        self.num_continuous_states = 0
        self.witnesses: list[Witness] = []
        self.periodic_events: list[PeriodicEvent] = []
        self.breakpoints: list[float] = []
        self.stiff = False

    # declarations -----------------------------------------------------------
    def declare_input_port(self, name: str, size: int) -> InputPort:
        self._check_new_port_name(name, self.input_ports)
        port = InputPort(self, name, int(size), len(self.input_ports))
        self.input_ports.append(port)
        return port

    def declare_output_port(
        self, name: str, size: int, calc: Callable[[Context, np.ndarray], None], *, feedthrough: bool = True
    ) -> OutputPort:
        self._check_new_port_name(name, self.output_ports)
        port = OutputPort(self, name, int(size), len(self.output_ports), calc, feedthrough)
        self.output_ports.append(port)
        return port

    def declare_continuous_state(self, size: int) -> None:
        self.num_continuous_states = int(size)

    def declare_witnesses(
        self,
        names: tuple[str, ...],
        function: Callable[[Context], np.ndarray],
        handler: Callable[[Context, str], bool | None],
        direction: int = -1,
        *,
        publish_only: bool = False,
    ) -> None:
        """Declare a group of witness functions evaluated together (see :class:`Witness`)."""
        self.witnesses.append(Witness(self, tuple(names), function, handler, direction, publish_only))

    def declare_periodic_event(
        self, period: float, callback: Callable[[Context], None], offset: float = 0.0, *, publish_only: bool = True
    ) -> None:
        """Run ``callback`` every ``period`` s; ``publish_only=False`` if it changes state the dynamics read."""
        if period <= 0:
            raise DiagramError(f"{self.name}: periodic event period must be > 0, got {period}")
        self.periodic_events.append(PeriodicEvent(self, float(period), float(offset), callback, publish_only))

    def declare_stiff(self) -> None:
        """Declare this block's dynamics stiff (e.g. a stiff ground spring): the simulator's ``auto`` method
        then integrates the diagram with a linearly implicit Rosenbrock-W method instead of an explicit one."""
        self.stiff = True

    def declare_breakpoints(self, times: list[float]) -> None:
        """Times where an input jumps: the integrator steps exactly onto them."""
        self.breakpoints.extend(float(t) for t in times)

    # overridables -----------------------------------------------------------
    def initial_continuous_state(self) -> np.ndarray:
        return np.zeros(self.num_continuous_states)

    def initial_discrete_state(self) -> object:
        """Any object the block's events update (a small dataclass, an array...)."""
        return None

    def create_scratch(self) -> object:
        """The block's per-context cache and work space (memo, work arrays, Pinocchio ``Data``).

        Called once per context, before the initial state; the block keeps nothing
        mutable on itself, so each context (each diagram or simulator) has its own.
        """
        return None

    def calc_derivatives(self, context: Context, out: np.ndarray) -> None:
        """Write dx/dt into ``out`` (only for blocks with continuous state)."""
        raise NotImplementedError(f"{type(self).__name__} declares continuous state but no derivatives")

    # look-up ----------------------------------------------------------------
    def input_port(self, name: str) -> InputPort:
        for port in self.input_ports:
            if port.name == name:
                return port
        raise DiagramError(f"{self.name} has no input port '{name}' (has {[p.name for p in self.input_ports]})")

    def output_port(self, name: str) -> OutputPort:
        for port in self.output_ports:
            if port.name == name:
                return port
        raise DiagramError(f"{self.name} has no output port '{name}' (has {[p.name for p in self.output_ports]})")

    def create_context(self) -> Context:
        return Context(self)

    def _check_new_port_name(self, name: str, ports: list) -> None:
        if any(p.name == name for p in ports):
            raise DiagramError(f"{self.name}: port '{name}' declared twice")

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name}>"


# --------------------------------------------------------------------------- diagram
class DiagramBuilder:
    """Collects blocks and connections, checks them, and builds a :class:`Diagram`."""

    def __init__(self) -> None:
        self._systems: list[System] = []
        self._connections: dict[InputPort, OutputPort] = {}

    def add(self, system: System) -> System:
        if any(s.name == system.name for s in self._systems):
            raise DiagramError(f"a block named '{system.name}' is already in the diagram")
        self._systems.append(system)
        return system

    def connect(self, source: OutputPort, sink: InputPort) -> None:
        for port in (source, sink):
            if port.system not in self._systems:
                raise DiagramError(f"{port!r}: block '{port.system.name}' was not added to the builder")
        if source.size != sink.size:
            raise DiagramError(f"size mismatch: {source!r} has size {source.size} but {sink!r} has size {sink.size}")
        if sink in self._connections:
            raise DiagramError(f"{sink!r} is already connected to {self._connections[sink]!r}")
        self._connections[sink] = source

    def build(self) -> Diagram:
        for system in self._systems:
            for port in system.input_ports:
                if port not in self._connections:
                    raise DiagramError(f"input {port!r} is not connected")
        order = self._sorted_outputs()
        return Diagram(list(self._systems), dict(self._connections), order)

    def _sorted_outputs(self) -> list[OutputPort]:
        """Topological order of all outputs; a cycle through feedthrough is an algebraic loop."""
        deps: dict[OutputPort, list[OutputPort]] = {}
        for system in self._systems:
            upstream = [self._connections[p] for p in system.input_ports]
            for out in system.output_ports:
                deps[out] = upstream if out.feedthrough else []
        order: list[OutputPort] = []
        state: dict[OutputPort, int] = {}  # 1 visiting, 2 done

        def visit(port: OutputPort, path: list[OutputPort]) -> None:
            mark = state.get(port, 0)
            if mark == 2:
                return
            if mark == 1:
                loop = path[path.index(port):] + [port]
                raise DiagramError("algebraic loop: " + " -> ".join(repr(p) for p in loop))
            state[port] = 1
            for dep in deps[port]:
                visit(dep, path + [port])
            state[port] = 2
            order.append(port)

        for port in deps:
            visit(port, [])
        return order


class Diagram:
    """A built diagram: blocks, their contexts' wiring, and the output order."""

    def __init__(self, systems: list[System], connections: dict[InputPort, OutputPort], order: list[OutputPort]):
        self.systems = systems
        self.connections = connections
        self.output_order = order
        self.num_continuous_states = sum(s.num_continuous_states for s in systems)

    def system(self, name: str) -> System:
        for s in self.systems:
            if s.name == name:
                return s
        raise DiagramError(f"no block named '{name}' in the diagram")

    def upstream_outputs(self, systems: list[System]) -> list[OutputPort]:
        """Outputs needed to evaluate these blocks' inputs, in evaluation order."""
        needed: set[OutputPort] = set()
        stack = [self.connections[p] for s in systems for p in s.input_ports]
        while stack:
            port = stack.pop()
            if port in needed:
                continue
            needed.add(port)
            if port.feedthrough:
                stack.extend(self.connections[p] for p in port.system.input_ports)
        return [p for p in self.output_order if p in needed]
