"""The robots falldet ships: biped4 and the reduced humanoids, by name (``robot=NAME``)."""

from __future__ import annotations

from pathlib import Path

from falldet import URDF_DIR

DEFAULT_URDF = URDF_DIR / "biped4.urdf"
#: The reduced humanoids' URDFs (``+experiment=reduce``), one ``<name>.urdf`` each.
REDUCED_URDF_DIR = URDF_DIR / "reduced"
DEFAULT_ROBOT = "biped4"


def packaged_robots() -> list[str]:
    """The robots falldet ships: biped4 and every reduced humanoid, by name (``robot=NAME``)."""
    return [DEFAULT_ROBOT, *sorted(path.stem for path in REDUCED_URDF_DIR.glob("*.urdf"))]


def packaged_urdf(name: str) -> Path:
    """The URDF of a packaged robot; a ValueError naming the known ones for any other name."""
    if name == DEFAULT_ROBOT:
        return DEFAULT_URDF
    path = REDUCED_URDF_DIR / f"{name}.urdf"
    if not path.is_file():
        raise ValueError(f"unknown robot '{name}'; packaged: {packaged_robots()} (or robot.urdf=PATH)")
    return path
