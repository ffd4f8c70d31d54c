"""The ``viz`` config group: how ``+experiment=animate`` shows the fall (standard library only, loaded by the CLI)."""

from __future__ import annotations

from dataclasses import dataclass

from falldet.checks import Checked
from falldet.errors import ConfigError


@dataclass
class VizConfig(Checked):
    live: bool = False  # serve the animation on 127.0.0.1 and wait (Enter or hold_s) before closing the server
    hold_s: float = 600.0  # s the live view stays up when nobody presses Enter
    port: int = 0  # the live view's web port on 127.0.0.1; 0: any free port
    html: bool = True  # write animation.html (self-contained) into the run directory
    start_timeout_s: float = 30.0  # s to wait for the meshcat server process to listen

    def check(self) -> None:
        if self.hold_s < 0:
            raise ConfigError(f"viz.hold_s must be >= 0, got {self.hold_s}")
        if not 0 <= self.port <= 65535:
            raise ConfigError(f"viz.port must be in [0, 65535], got {self.port}")
        if not self.start_timeout_s > 0:
            raise ConfigError(f"viz.start_timeout_s must be > 0, got {self.start_timeout_s}")
