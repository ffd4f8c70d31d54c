"""``robot``: which robot a scenario simulates (the ``robot=NAME`` group sets the name and its controller gains)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from falldet.errors import ConfigError
from falldet.robots.model import Robot
from falldet.robots.packaged import DEFAULT_ROBOT, packaged_urdf


@dataclass
class RobotConfig:
    """``robot``: which robot (group ``robot=NAME`` sets the name and the robot's own controller gains)."""

    name: str = DEFAULT_ROBOT  # a packaged robot: biped4 or a reduced humanoid in urdf/reduced/
    urdf: str = ""  # a user's planar URDF (docs/robots.md); overrides name when set

    def urdf_path(self) -> Path:
        """The URDF to load: ``urdf`` when set, else the packaged robot ``name``'s (ConfigError if unknown)."""
        if self.urdf:
            return Path(self.urdf)
        try:
            return packaged_urdf(self.name)
        except ValueError as exc:
            raise ConfigError(f"robot.name: {exc}") from None

    def load(self) -> Robot:
        """The robot's model, loaded and checked."""
        return Robot.from_urdf(self.urdf_path())
