"""Per-trajectory robot variation (``variability=none|randomized``): the robot is not the same twice.

With ``randomized``, every trajectory of a data set draws, from its own generator
``numpy.random.default_rng([dataset.seed, trajectory_id, 1])`` (a stream apart from the
fault's ``[seed, id]``), a mass scale and a CoM offset along each link, the foot's friction
coefficient, a ground stiffness scale (used by the compliant contact model), scales of the
PD controller's joint gains and a small initial lean. Every drawn value is a column of
``trajectories.parquet`` (:data:`falldet.schema.VARIATION_COLUMNS`); with ``none`` the
columns hold the nominal values and the simulation is exactly the nominal one.

The simulated plant and the fall monitor use the varied robot; the controller's gravity
compensation and CoM feedback use the nominal URDF model (``scenario.build``'s
``controller_robot``), as a real robot's controller knows only its model, and its gains
vary too. The learning side never sees the variation: its features use the nominal
URDF model, as a detector on a real robot does not know the robot's true masses.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from falldet.checks import Checked
from falldet.errors import ConfigError
from falldet.robots.model import Robot, standing_state
from falldet.schema import FIRST_ACTUATED, LINK_NAMES, VARIATION_COLUMNS
from falldet.sim.config import ScenarioConfig

#: Each link's long axis in its own frame: the CoM offset moves the CoM along it (the foot runs heel to toe
#: along x; shank, thigh and torso run up along z).
LINK_AXES: dict[str, tuple[float, float, float]] = {
    "foot": (1.0, 0.0, 0.0), "shank": (0.0, 0.0, 1.0), "thigh": (0.0, 0.0, 1.0), "torso": (0.0, 0.0, 1.0)}


class VariabilityKind(StrEnum):
    """``variability.kind`` (group ``variability=none|randomized``)."""

    none = "none"  # the nominal robot in every trajectory
    randomized = "randomized"  # per-trajectory draws from the ranges below


@dataclass
class VariabilityConfig(Checked):
    """Uniform ranges ``[min, max]`` of the per-trajectory variation (used only when ``kind=randomized``)."""

    kind: VariabilityKind = VariabilityKind.none
    mass_scale: list[float] = field(default_factory=lambda: [0.9, 1.1])  # per link, times the URDF mass
    com_offset: list[float] = field(default_factory=lambda: [-0.01, 0.01])  # m along each link's long axis
    friction: list[float] = field(default_factory=lambda: [0.6, 1.0])  # foot-ground Coulomb coefficient
    stiffness_scale: list[float] = field(default_factory=lambda: [0.5, 2.0])  # times plant.stiffness (compliant)
    kp_scale: list[float] = field(default_factory=lambda: [0.9, 1.1])  # times controller.kp (all joints)
    kd_scale: list[float] = field(default_factory=lambda: [0.9, 1.1])  # times controller.kd (all joints)
    lean: list[float] = field(default_factory=lambda: [-0.02, 0.02])  # rad added to the initial ankle angle

    def check(self) -> None:
        """Clear errors for ranges that make no sense (OmegaConf checks ``kind``)."""
        for name in RANGES:
            values = list(getattr(self, name))
            if len(values) != 2:
                raise ConfigError(f"variability.{name} needs 2 values [min, max], got {values}")
            low, high = values
            if low > high:
                raise ConfigError(f"variability.{name}: range min {low} > max {high}")
            if name in POSITIVE_RANGES and not low > 0:
                raise ConfigError(f"variability.{name} must be > 0, got [{low}, {high}]")


#: Ranges that must stay strictly positive (scales and the friction coefficient).
POSITIVE_RANGES: tuple[str, ...] = ("mass_scale", "friction", "stiffness_scale", "kp_scale", "kd_scale")
RANGES: tuple[str, ...] = (*POSITIVE_RANGES, "com_offset", "lean")


@dataclass(frozen=True)
class Variation:
    """One trajectory's robot: per-link mass scales and CoM offsets (``LINK_NAMES`` order) and the rest."""

    mass_scale: tuple[float, ...]
    com_offset: tuple[float, ...]
    friction: float
    stiffness_scale: float
    kp_scale: float
    kd_scale: float
    lean: float

    def row(self) -> dict[str, float]:
        """The ``var_*`` columns of the trajectories table."""
        values = [*self.mass_scale, *self.com_offset, self.friction, self.stiffness_scale, self.kp_scale,
                  self.kd_scale, self.lean]
        return dict(zip(VARIATION_COLUMNS, (float(v) for v in values), strict=True))

    def is_nominal(self, scenario: ScenarioConfig) -> bool:
        """Whether this is the scenario's own robot (nothing to change)."""
        return self == nominal_variation(scenario)


def nominal_variation(scenario: ScenarioConfig) -> Variation:
    """The values ``variability=none`` records: unit scales, no offsets or lean, the configured friction."""
    n = len(LINK_NAMES)
    return Variation((1.0,) * n, (0.0,) * n, float(scenario.plant.friction), 1.0, 1.0, 1.0, 0.0)


def draw_variation(cfg: VariabilityConfig, scenario: ScenarioConfig, seed: int, trajectory_id: int) -> Variation:
    """Trajectory ``trajectory_id``'s variation, from ``default_rng([seed, trajectory_id, 1])`` (nominal if none).

    The draws come in a fixed order (masses, CoM offsets per link, friction, stiffness,
    kp, kd, lean), so a trajectory's robot depends only on the seed, its id and the ranges.
    """
    if cfg.kind == VariabilityKind.none:
        return nominal_variation(scenario)
    rng = np.random.default_rng([seed, trajectory_id, 1])
    n = len(LINK_NAMES)
    mass = tuple(float(x) for x in rng.uniform(*cfg.mass_scale, size=n))
    com = tuple(float(x) for x in rng.uniform(*cfg.com_offset, size=n))
    friction, stiffness, kp, kd, lean = (float(rng.uniform(*getattr(cfg, name)))
                                         for name in ("friction", "stiffness_scale", "kp_scale", "kd_scale", "lean"))
    return Variation(mass, com, friction, stiffness, kp, kd, lean)


def apply_variation(scenario: ScenarioConfig, robot: Robot, variation: Variation
                    ) -> tuple[ScenarioConfig, Robot, np.ndarray | None]:
    """``(scenario, robot, q0)`` of a varied trajectory; the nominal variation returns the inputs and ``q0=None``.

    ``q0`` is the standing posture with the lean added to the ankle angle: the foot stays
    flat on the ground and the whole body above it tilts (positive: forward).
    """
    if variation.is_nominal(scenario):
        return scenario, robot, None
    cfg = copy.deepcopy(scenario)
    cfg.plant.friction = variation.friction
    cfg.plant.stiffness = float(cfg.plant.stiffness) * variation.stiffness_scale
    cfg.controller.kp = [float(k) * variation.kp_scale for k in cfg.controller.kp]
    cfg.controller.kd = [float(k) * variation.kd_scale for k in cfg.controller.kd]
    varied = robot.varied(
        dict(zip(LINK_NAMES, variation.mass_scale, strict=True)),
        {link: offset * np.asarray(LINK_AXES[link]) for link, offset in zip(LINK_NAMES, variation.com_offset,
                                                                              strict=True)})
    q0 = standing_state(varied, np.asarray(cfg.controller.q_ref, dtype=float))
    q0[FIRST_ACTUATED] += variation.lean
    return cfg, varied, q0
