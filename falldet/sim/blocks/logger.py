"""Logger: records the samples table of the dataset schema at a fixed period."""

from __future__ import annotations

import numpy as np

from falldet.errors import ConfigError
from falldet.schema import (
    CONTACT_FORCE_COLUMNS,
    EXTERNAL_FORCE_COLUMNS,
    MEASURED_COLUMNS,
    Q_NAMES,
    SAMPLE_COLUMNS,
    TORQUE_COLUMNS,
    V_NAMES,
)
from falldet.sim.engine.framework import Context, System

#: The logger's input ports and the sample columns each fills, in the order of SAMPLE_COLUMNS after "t".
PORT_COLUMNS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("state", Q_NAMES + V_NAMES),
    ("tau", TORQUE_COLUMNS),
    ("f_ext", EXTERNAL_FORCE_COLUMNS),
    ("contact_forces", CONTACT_FORCE_COLUMNS),
    ("contact_mode", ("contact_mode",)),
)
assert ("t", *(c for _, cols in PORT_COLUMNS for c in cols)) == SAMPLE_COLUMNS, "logger ports out of schema order"


class Logger(System):
    """Samples state, torques, external force, ground reactions and contact mode every ``period`` s.

    The rows live in the context (a list of arrays), so one logger block can serve
    several simulations. With ``measured=True`` (``sensors=realistic``) it has one more input,
    ``measurements``, logged as :data:`MEASURED_COLUMNS` after the true columns.
    """

    def __init__(self, period: float = 0.03, name: str = "logger", *, measured: bool = False) -> None:
        super().__init__(name)
        if period <= 0:
            raise ConfigError(f"sim.record_period must be > 0, got {period}")
        self.period = float(period)
        self.ports = [self.declare_input_port(port, len(columns)) for port, columns in PORT_COLUMNS]
        self.columns: tuple[str, ...] = SAMPLE_COLUMNS
        if measured:
            self.ports.append(self.declare_input_port("measurements", len(MEASURED_COLUMNS)))
            self.columns = SAMPLE_COLUMNS + MEASURED_COLUMNS
        self.declare_periodic_event(self.period, self._record)

    def initial_discrete_state(self) -> list[np.ndarray]:
        return []

    def _record(self, ctx: Context) -> None:
        ctx.discrete.append(np.concatenate(([ctx.time], *(port.value(ctx) for port in self.ports))))

    @staticmethod
    def table(ctx: Context) -> np.ndarray:
        """The recorded rows as an (n, len(columns)) array (``columns``: SAMPLE_COLUMNS, then any measured ones)."""
        if not ctx.discrete:
            return np.zeros((0, len(ctx.system.columns)))
        return np.vstack(ctx.discrete)
