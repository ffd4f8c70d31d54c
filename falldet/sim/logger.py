"""Logger: records the samples table of the dataset schema at a fixed period."""

from __future__ import annotations

import numpy as np

from falldet.errors import ConfigError
from falldet.schema import SAMPLE_COLUMNS
from falldet.sim.framework import Context, System


class Logger(System):
    """Samples state, torques, external force, ground reactions and contact mode every ``period`` s.

    The rows live in the context (a list of arrays), so one logger block can serve
    several simulations.
    """

    def __init__(self, period: float = 0.03, name: str = "logger") -> None:
        super().__init__(name)
        if period <= 0:
            raise ConfigError(f"sim.record_period must be > 0, got {period}")
        self.period = float(period)
        self.declare_input_port("state", 12)
        self.declare_input_port("tau", 3)
        self.declare_input_port("f_ext", 2)
        self.declare_input_port("contact_forces", 4)
        self.declare_input_port("contact_mode", 1)
        self.declare_periodic_event(self.period, self._record)

    def initial_discrete_state(self) -> list[np.ndarray]:
        return []

    def _record(self, ctx: Context) -> None:
        ctx.discrete.append(np.concatenate(([ctx.time], *ctx.inputs)))

    @staticmethod
    def table(ctx: Context) -> np.ndarray:
        """The recorded rows as an (n, len(SAMPLE_COLUMNS)) array."""
        if not ctx.discrete:
            return np.zeros((0, len(SAMPLE_COLUMNS)))
        return np.vstack(ctx.discrete)
