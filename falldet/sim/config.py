"""The standing scenario's typed config: the ``robot``, ``plant``, ``controller``, ``fault``, ``prepush``,
``monitor``, ``sim`` and ``sensors`` groups of the app config (:mod:`falldet.experiments.app.config` assembles
them). They fix the keys and types, so a mistyped override is an error;
:meth:`ScenarioConfig.check` checks the numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from falldet.checks import Checked
from falldet.errors import ConfigError
from falldet.robots.config import RobotConfig
from falldet.robots.gains import Gains
from falldet.schema import FaultType
from falldet.sim.blocks.sensors import SensorsConfig

DEFAULT_DURATION = {FaultType.abrupt: 0.075, FaultType.incipient: 1.0, FaultType.intermittent: 0.075,
                    FaultType.none: 0.0}

class ContactModel(StrEnum):
    """``plant.contact``: the ground model."""

    rigid = "rigid"  # hybrid unilateral constraints with Coulomb friction and impacts
    compliant = "compliant"  # the paper's spring-damper ground with regularised friction


class FootPitchReference(StrEnum):
    """``controller.foot_pitch_reference``: the foot pitch the foot-flat term regulates to."""

    flat = "flat"  # zero: the sole level (the paper's controller; every measured figure of the docs)
    rest = "rest"  # the pitch the sole settles at under the standing load (zero on the rigid ground)


class IntegrationMethod(StrEnum):
    """``sim.method``: the Runge-Kutta pair of the simulator."""

    dopri5 = "dopri5"  # Dormand-Prince 5(4)
    bosh3 = "bosh3"  # Bogacki-Shampine 3(2)
    ros34pw2 = "ros34pw2"  # Rosenbrock-W 3(2), linearly implicit in the stiff terms (compliant ground)
    auto = "auto"  # ros34pw2 for the compliant ground, dopri5 for the rigid contact


@dataclass
class PlantConfig:
    contact: ContactModel = ContactModel.rigid
    friction: float = 0.8
    baumgarte: float = 20.0
    stiffness: float = 2.0e5
    damping: float = 5.0e2
    tangential_stiffness: float = 2.0e5
    tangential_damping: float = 5.0e2


@dataclass
class ControllerConfig:
    enabled: bool = True
    q_ref: list[float] = field(default_factory=lambda: [0.05, -0.10, 0.05])  # ankle, knee, hip (rad)
    kp: list[float] = field(default_factory=lambda: [800.0, 600.0, 400.0])
    kd: list[float] = field(default_factory=lambda: [30.0, 20.0, 12.0])
    torque_limit: list[float] = field(default_factory=lambda: [250.0, 300.0, 300.0])
    com_x_ref: float = 0.04  # m ahead of the ankle, inside the support polygon [-0.05, 0.216]
    k_com: float = 0.0
    d_com: float = 350.0  # N s/m: damps the whole-body sway
    k_foot: float = 200.0
    d_foot: float = 20.0
    foot_pitch_reference: FootPitchReference = FootPitchReference.flat
    gravity_compensation: bool = True


@dataclass
class FaultConfig:
    type: FaultType = FaultType.abrupt
    magnitude: float = 0.0  # N, signed along the direction
    #: degrees: 0 forward (+x), 90 to the robot's left; a planar robot takes 0 or 180 (backward: the sign flipped)
    direction: float = 0.0
    onset: float = 3.0  # s
    duration: float | None = None  # s; None: 0.075 (abrupt, intermittent) or 1.0 (incipient)
    # intermittent only: the first of its two pushes (same duration); magnitude/onset above are the second
    first_magnitude: float = 0.0  # N, signed along +x
    first_onset: float = 1.0  # s, must end before onset


@dataclass
class PrepushConfig:
    magnitude: float = 0.0
    onset: float = 0.0
    duration: float = 0.075


@dataclass
class MonitorConfig:
    lift_height: float = 1e-3  # m: heel/toe above this counts as a lift
    liftoff_height: float = 5e-3  # m: heel and toe both above this is a fall (foot left the ground)
    stop_on_fall: bool = True


@dataclass
class SimConfig:
    t_final: float = 10.0
    record_period: float = 0.03
    # against a 1e-9 reference: fall times within 1 ms, joint angles within 3e-3 rad (benchmarks/)
    rtol: float = 1e-4
    atol: float = 1e-5
    max_step: float = 0.05
    method: IntegrationMethod = IntegrationMethod.auto


@dataclass
class ScenarioConfig(Checked):
    """Everything that determines one trajectory."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    fault: FaultConfig = field(default_factory=FaultConfig)
    prepush: PrepushConfig = field(default_factory=PrepushConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)  # group sensors=ideal|realistic

    def check(self) -> None:
        """Reject settings that make no sense, with a message naming the setting.

        The choices (``fault.type``, ``plant.contact``, ``sim.method``) are enums, checked by
        OmegaConf when the config is composed; this checks the numbers.
        """
        checks = {
            "fault.duration": fault_duration(self.fault), "fault.onset": self.fault.onset,
            "prepush.duration": self.prepush.duration, "prepush.onset": self.prepush.onset, "sim.rtol": self.sim.rtol,
            "plant.damping": self.plant.damping, "plant.tangential_damping": self.plant.tangential_damping,
        }
        for key, value in checks.items():
            if value < 0:
                raise ConfigError(f"{key} must be >= 0, got {value}")
        positive = {"sim.t_final": self.sim.t_final, "sim.record_period": self.sim.record_period,
                    "sim.max_step": self.sim.max_step, "sim.atol": self.sim.atol, "plant.friction": self.plant.friction,
                    "plant.stiffness": self.plant.stiffness,
                    "plant.tangential_stiffness": self.plant.tangential_stiffness}
        for key, value in positive.items():
            if not value > 0:
                raise ConfigError(f"{key} must be > 0, got {value}")
        for key in ("q_ref", "kp", "kd", "torque_limit"):
            values = list(getattr(self.controller, key))
            if len(values) != 3:
                raise ConfigError(f"controller.{key} needs 3 values (ankle, knee, hip), got {values}")
        self.robot.check_whole()
        check_direction(self.fault.direction, self.robot, "fault.direction")
        if any(t <= 0 for t in self.controller.torque_limit):
            raise ConfigError(f"controller.torque_limit must be > 0, got {list(self.controller.torque_limit)}")


def check_direction(azimuth: float, robot: RobotConfig, key: str) -> None:
    """A push's azimuth (degrees) must be a finite number, and 0 or 180 for a planar robot (its sagittal plane)."""
    if not math.isfinite(azimuth):
        raise ConfigError(f"{key} must be a finite number of degrees (0 forward, 90 to the robot's left), got "
                          f"{azimuth}")
    if not robot.whole and azimuth % 360.0 not in (0.0, 180.0):
        raise ConfigError(f"{key}={azimuth:g}: robot={robot.name} is planar and is pushed in its sagittal plane "
                          f"only (0 or 180); a push from the side needs the whole robot (robot.model=whole: "
                          f"robot=g1_3d, robot=talos_3d)")


def direction_sign(azimuth: float) -> float:
    """A planar push's sign from its azimuth: -1 backward (180), +1 forward (0)."""
    return -1.0 if azimuth % 360.0 == 180.0 else 1.0


def tuned_gains(c: ControllerConfig) -> Gains:
    """The controller's gains as :func:`falldet.robots.gains.similar_gains` carries them to another robot."""
    return Gains(tuple(c.kp), tuple(c.kd), c.d_com, c.k_foot, c.d_foot)


def fault_duration(fault) -> float:
    """The fault's duration: as configured, or the default of its type."""
    return DEFAULT_DURATION[fault.type] if fault.duration is None else float(fault.duration)


