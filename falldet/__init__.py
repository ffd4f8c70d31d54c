"""falldet: fall prediction for a planar four-link biped (simulation, data sets, detectors)."""

from pathlib import Path

__version__ = "0.1.0"

PACKAGE_DIR = Path(__file__).resolve().parent


def _resource_dir(name: str) -> Path:
    """A top-level resource folder (urdf/, conf/): inside the wheel, or beside the package in a checkout."""
    packaged = PACKAGE_DIR / name
    return packaged if packaged.is_dir() else PACKAGE_DIR.parent / name


URDF_DIR = _resource_dir("urdf")
CONF_DIR = _resource_dir("conf")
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
