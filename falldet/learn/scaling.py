"""Dimensionless features (``features.dimensionless=true``): each feature over its robot's scale of its unit.

Two robots of one shape but other sizes and masses fall alike on their own clocks (dynamic
similarity: the rule of :mod:`falldet.robots.gains`, checked by ``tests/robots/test_gains.py``). Their
features then differ by constant factors, a length by the ratio of the robots' lengths, a
velocity by the square root of it, and so on; divided by each robot's own scales they agree.
A detector trained on one robot can read another's features only in such common units.

The scales of a robot (:class:`RobotScale`):

- length ``l``: the **standing CoM height** above the sole, at the controller's reference posture.
  It is the length of the inverted pendulum whose fall the features describe (the capture
  point's time constant is ``sqrt(l / g)``, the ``omega`` of ``xcom_*``), every robot meeting the
  URDF contract has it, and the gains rule scales the CoM and foot gains with the same height.
  (The ankle-to-hip distance, the gait literature's leg length, would ignore the torso, which
  holds most of the mass.)
- mass ``m``: the robot's total mass; gravity ``g``: the model's.

Each feature's unit (:data:`FEATURE_UNITS`) and the scale it is divided by, from the unit's exponents of
kg, m and s (:data:`UNIT_DIMENSIONS`: the mass over ``m``, the length over ``l``, the time over ``sqrt(l / g)``):
lengths over ``l``, velocities over ``sqrt(g l)``, angles unchanged, angular rates over
``sqrt(g / l)`` (times the pendulum time ``sqrt(l / g)``), angular momenta over ``m l sqrt(g l)``;
the units no feature has yet (forces, times, accelerations, torques, energies, powers) follow the
same rule, so a feature added with its unit is scaled without more code.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from falldet.errors import ConfigError, DatasetError
from falldet.robots.model import Robot
from falldet.schema import FIRST_ACTUATED

#: Each unit's dimension: its exponents of kilogram, metre and second. Its scale is m^a l^b (sqrt(l / g))^c.
UNIT_DIMENSIONS: dict[str, tuple[int, int, int]] = {
    "1": (0, 0, 0),
    "rad": (0, 0, 0),
    "m": (0, 1, 0),
    "s": (0, 0, 1),
    "m/s": (0, 1, -1),
    "m/s^2": (0, 1, -2),
    "rad/s": (0, 0, -1),
    "kg": (1, 0, 0),
    "N": (1, 1, -2),
    "N m": (1, 2, -2),
    "J": (1, 2, -2),
    "W": (1, 2, -3),
    "kg m^2/s": (1, 2, -1),
}

_LENGTHS = ("p_com_x", "toe_minus_com_x", "heel_minus_toe_x", "heel_minus_toe_z", "p_com_z", "p_heel_x", "p_heel_z",
            "p_toe_x", "p_toe_z", "p_fmid_x", "p_fmid_z", "p_contact_x", "p_contact_z", "cop_x", "com_minus_heel_x",
            "com_minus_fmid_x", "com_minus_contact_x", "xcom_minus_toe_x", "xcom_minus_heel_x", "foot_x", "foot_z",
            "xcom_x")
_VELOCITIES = ("v_com_x", "v_com_z", "v_foot_x", "v_foot_z")
_ANGLES = ("torso_angle", "foot_angle", "ankle", "knee", "hip")
_RATES = ("v_torso_angle", "v_foot_angle", "v_ankle", "v_knee", "v_hip")
_MOMENTA = ("L_cop_minus_L_com", "L_sum_signed", "L_com", "L_cop")
_RATIOS = ("xcom_past_edge", "cop_to_edge")  # in foot lengths (falldet.learn.support)

#: The unit of every feature :func:`falldet.learn.features.compute_features` produces.
FEATURE_UNITS: dict[str, str] = (
    dict.fromkeys(_LENGTHS, "m") | dict.fromkeys(_VELOCITIES, "m/s") | dict.fromkeys(_ANGLES, "rad")
    | dict.fromkeys(_RATES, "rad/s") | dict.fromkeys(_MOMENTA, "kg m^2/s") | dict.fromkeys(_RATIOS, "1")
)


@dataclass(frozen=True)
class RobotScale:
    """A robot's length (standing CoM height, m), mass (kg) and gravity (m/s^2): the units of its dimensionless
    features."""

    length: float
    mass: float
    gravity: float

    def __post_init__(self) -> None:
        for name in ("length", "mass", "gravity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"a robot's {name} scale must be a finite number > 0, got {value}")

    @classmethod
    def standing(cls, robot: Robot, q_joints: Sequence[float]) -> RobotScale:
        """The scales of ``robot`` standing with the sole flat on z = 0 and its joints at ``q_joints``
        (``controller.q_ref``)."""
        q = np.zeros(robot.model.nq)
        q[FIRST_ACTUATED:] = np.asarray(q_joints, dtype=float)
        return cls(length=float(robot.com(q)[0][1]), mass=robot.mass, gravity=robot.gravity)

    @property
    def time(self) -> float:
        """The pendulum time sqrt(l / g), s."""
        return self.of("s")

    def of(self, unit: str) -> float:
        """The scale a quantity in ``unit`` (a key of :data:`UNIT_DIMENSIONS`) is divided by."""
        if unit not in UNIT_DIMENSIONS:
            raise ConfigError(f"no scale for unit {unit!r}; known units: {sorted(UNIT_DIMENSIONS)}")
        kilogram, metre, second = UNIT_DIMENSIONS[unit]
        return self.mass**kilogram * self.length**metre * math.sqrt(self.length / self.gravity) ** second

    def to_dict(self) -> dict[str, float]:
        """The three scales and the pendulum time (results.json)."""
        return {"length": self.length, "mass": self.mass, "gravity": self.gravity, "time": self.time}


def feature_scales(names: Sequence[str], scale: RobotScale) -> np.ndarray:
    """The divisor of each feature of ``names``, in order."""
    unknown = [n for n in names if n not in FEATURE_UNITS]
    if unknown:
        raise DatasetError(f"features without a unit (falldet.learn.scaling.FEATURE_UNITS): {unknown}")
    return np.array([scale.of(FEATURE_UNITS[n]) for n in names])


def dimensionless(features_df: pd.DataFrame, scale: RobotScale) -> pd.DataFrame:
    """A copy of a features table with every feature column divided by its scale (``trajectory_id, t,
    contact_mode`` and other columns unchanged)."""
    names = [c for c in features_df.columns if c in FEATURE_UNITS]
    out = features_df.copy()
    out[names] = features_df[names].to_numpy(dtype=float) / feature_scales(names, scale)
    return out


def in_units_of(features_df: pd.DataFrame, scale: RobotScale, target: RobotScale) -> pd.DataFrame:
    """A copy of a features table of the robot of ``scale`` with every feature in the units of the robot of
    ``target``: its dimensionless value times the target's scale (what a similar robot of the target's size
    would show)."""
    names = [c for c in features_df.columns if c in FEATURE_UNITS]
    out = features_df.copy()
    ratio = feature_scales(names, target) / feature_scales(names, scale)
    out[names] = features_df[names].to_numpy(dtype=float) * ratio
    return out


__all__ = ["FEATURE_UNITS", "UNIT_DIMENSIONS", "RobotScale", "dimensionless", "feature_scales", "in_units_of"]
