"""What the state estimate of a whole 3D robot needs to know of its body beyond the URDF: which links are its feet,
where their soles are, where its IMU and its trunk are (``robot.model=whole``, docs/robots3d.md)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class SolePlate:
    """A foot's flat sole: its URDF link, and the plate's centre and half sizes (m) in that link's frame."""

    link: str
    centre: tuple[float, float, float]
    half: tuple[float, float, float]

    def bottom_corners(self) -> np.ndarray:
        """(4, 3): the bottom corners in the link's frame, counter-clockwise seen from above from the rear right."""
        c, h = np.asarray(self.centre), np.asarray(self.half)
        return c + np.array([[-h[0], -h[1], -h[2]], [h[0], -h[1], -h[2]], [h[0], h[1], -h[2]], [-h[0], h[1], -h[2]]])


@dataclass(frozen=True)
class WholeBody:
    """A whole robot's URDF with its soles (left, right), its IMU's link and its trunk's link."""

    name: str
    urdf: Path
    soles: tuple[SolePlate, SolePlate]
    imu_link: str
    trunk_link: str


__all__ = ["SolePlate", "WholeBody"]
