"""Disturbance: rectangular force pulses on the torso (the pre-push and the fault)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from falldet.errors import ConfigError
from falldet.schema import EXTERNAL_FORCE_COLUMNS
from falldet.sim.engine.framework import Context, System


@dataclass(frozen=True)
class Pulse:
    """A horizontal force of ``magnitude`` N (signed along +x) on [onset, onset + duration)."""

    magnitude: float
    onset: float
    duration: float

    def __post_init__(self) -> None:
        if self.duration < 0:
            raise ConfigError(f"pulse duration must be >= 0, got {self.duration}")
        if self.onset < 0:
            raise ConfigError(f"pulse onset must be >= 0, got {self.onset}")


class Disturbance(System):
    """Sum of pulses as the external force (x, z) on the torso; pulse edges are breakpoints."""

    def __init__(self, pulses: list[Pulse], name: str = "disturbance") -> None:
        super().__init__(name)
        self.pulses = [p for p in pulses if p.duration > 0 and p.magnitude != 0]
        self._windows = [(p.onset, p.onset + p.duration, p.magnitude) for p in self.pulses]
        self.declare_output_port("f_ext", len(EXTERNAL_FORCE_COLUMNS), self._calc, feedthrough=False)
        self.declare_breakpoints([t for p in self.pulses for t in (p.onset, p.onset + p.duration)])

    def force_at(self, t: float) -> float:
        """The horizontal force at time t (N); a loop, on the hot path (every derivative evaluation)."""
        force = 0.0
        for start, end, magnitude in self._windows:
            if start <= t < end:
                force += magnitude
        return force

    def _calc(self, ctx: Context, out: np.ndarray) -> None:
        out[0] = self.force_at(ctx.time)  # x, z of EXTERNAL_FORCE_COLUMNS
        out[1] = 0.0
