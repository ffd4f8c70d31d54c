"""``robot``: which robot a scenario simulates (the ``robot=NAME`` group sets the name and its controller gains)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from falldet.errors import ConfigError
from falldet.robots.model import Robot
from falldet.robots.packaged import DEFAULT_ROBOT, packaged_urdf

#: The whole 3D robots ``robot.model=whole`` simulates (in MuJoCo, docs/robots3d.md), by their planar name.
WHOLE_ROBOTS: tuple[str, ...] = ("g1", "talos")


class RobotModel(StrEnum):
    """``robot.model``: the planar reduction (falldet's own simulator) or the whole 3D robot (MuJoCo)."""

    planar = "planar"
    whole = "whole"


@dataclass
class RobotConfig:
    """``robot``: which robot (group ``robot=NAME`` sets the name and the robot's own controller gains).

    With ``model=whole`` (``robot=g1_3d``, ``robot=talos_3d``) the trajectories are the whole robot's, from its URDF in
    example-robot-data; :meth:`load` is still the planar reduction of the same name, whose scales and gains the
    3D path takes.
    """

    name: str = DEFAULT_ROBOT  # a packaged robot: biped4 or a reduced humanoid in urdf/reduced/
    urdf: str = ""  # a user's planar URDF (docs/robots.md); overrides name when set
    model: RobotModel = RobotModel.planar

    @property
    def whole(self) -> bool:
        """The trajectories are the whole 3D robot's (``model=whole``)."""
        return self.model == RobotModel.whole

    def check_whole(self) -> None:
        """A whole 3D robot must be one falldet models in 3D (not a user's planar URDF)."""
        if self.whole and (self.urdf or self.name not in WHOLE_ROBOTS):
            raise ConfigError(f"robot.model=whole simulates the whole robots {list(WHOLE_ROBOTS)} "
                              f"(robot=g1_3d, robot=talos_3d), not robot.name={self.name!r}"
                              + (f" with robot.urdf={self.urdf}" if self.urdf else ""))

    def source_urdf(self) -> Path:
        """The URDF the trajectories are simulated from: the planar one, or the whole robot's in
        example-robot-data (``model=whole``)."""
        if not self.whole:
            return self.urdf_path()
        from falldet.robots.reduce.humanoids import humanoid_spec, robots_dir

        self.check_whole()
        return robots_dir() / humanoid_spec(self.name).urdf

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
