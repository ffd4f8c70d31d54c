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
