"""The ``humanoid3d`` group: one push of a whole 3D humanoid, and its thresholds by direction (pure dataclasses).

Its own module, not ``mujoco/config.py``: the planar MuJoCo source's data set key hashes what its simulate
function imports, and this group is not part of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from falldet.checks import Checked
from falldet.errors import ConfigError
from falldet.robots.config import WHOLE_ROBOTS
from falldet.schema import SECTOR_AZIMUTHS

#: The eight azimuths of the direction tables (degrees): forward, every 45 degrees counter-clockwise.
AZIMUTHS: tuple[float, ...] = SECTOR_AZIMUTHS


#: ``humanoid3d.robot``: the whole 3D humanoids of example-robot-data (docs/robots3d.md), robots.config's list.
Humanoid3D = StrEnum("Humanoid3D", [(name, name) for name in WHOLE_ROBOTS])


class PushKind(StrEnum):
    """``humanoid3d.kind``: the push's duration, as the planar pushes' (abrupt 0.075 s, incipient 1 s)."""

    abrupt = "abrupt"
    incipient = "incipient"


@dataclass
class Humanoid3DConfig(Checked):
    """``humanoid3d.*``: one push (``+experiment=push3d``) and the thresholds by direction
    (``+experiment=calibrate3d``) of a whole 3D humanoid in MuJoCo; docs/robots3d.md."""

    robot: Humanoid3D = Humanoid3D.g1
    kind: PushKind = PushKind.abrupt
    magnitude: float = 100.0  # N
    direction: float = 0.0  # degrees: 0 forward, 90 to the robot's left
    onset: float = 1.0  # s after the robot is at rest
    t_final: float = 6.0  # s
    #: +experiment=calibrate3d: the azimuths (degrees) and the bisection's tolerance per kind (N)
    azimuths: list[float] = field(default_factory=lambda: list(AZIMUTHS))
    tolerance_abrupt: float = 2.0
    tolerance_incipient: float = 0.5

    def check(self) -> None:
        values = {"humanoid3d.magnitude": self.magnitude, "humanoid3d.direction": self.direction,
                  "humanoid3d.onset": self.onset, "humanoid3d.t_final": self.t_final}
        for key, value in values.items():
            if not math.isfinite(value):
                raise ConfigError(f"{key} must be a finite number, got {value}")
        if self.magnitude < 0:
            raise ConfigError(f"humanoid3d.magnitude must be >= 0 N (humanoid3d.direction gives the side), got "
                              f"{self.magnitude}")
        if not 0 <= self.onset < self.t_final:
            raise ConfigError(f"humanoid3d.onset must be in [0, humanoid3d.t_final={self.t_final}), got {self.onset}")
        bad = [a for a in self.azimuths if not math.isfinite(a)]
        if bad or not self.azimuths:
            raise ConfigError(f"humanoid3d.azimuths must be a non-empty list of finite degrees, got {self.azimuths}")
        if not (self.tolerance_abrupt > 0 and self.tolerance_incipient > 0):
            raise ConfigError("humanoid3d.tolerance_abrupt and humanoid3d.tolerance_incipient must be > 0 N")


__all__ = ["AZIMUTHS", "Humanoid3D", "Humanoid3DConfig", "PushKind"]
