"""The standing scenario: its typed config, the block diagram built from it, one trajectory run.

The dataclasses here are the ``robot``, ``plant``, ``controller``, ``fault``, ``prepush``,
``monitor`` and ``sim`` groups of the app config (:mod:`falldet.experiments.config`
assembles them); they fix the keys and types, so a mistyped override is an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import pandas as pd

from falldet.errors import ConfigError
from falldet.robots.config import RobotConfig
from falldet.robots.gains import Gains
from falldet.robots.model import Robot, standing_state
from falldet.schema import FaultType
from falldet.sim.compliant_contact import CompliantContact
from falldet.sim.controller import PDController
from falldet.sim.detector import FallDetector
from falldet.sim.disturbance import Disturbance, Pulse
from falldet.sim.foot import FootDynamics
from falldet.sim.framework import DiagramBuilder
from falldet.sim.logger import Logger
from falldet.sim.monitor import FallMonitor
from falldet.sim.plant import BipedPlant
from falldet.sim.rigid_contact import RigidContact
from falldet.sim.sensors import Sensors, SensorsConfig, validate_sensors
from falldet.sim.simulator import Simulator

DEFAULT_DURATION = {FaultType.abrupt: 0.075, FaultType.incipient: 1.0, FaultType.intermittent: 0.075,
                    FaultType.none: 0.0}


# ----------------------------------------------------------------------------- config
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
    magnitude: float = 0.0  # N, signed along +x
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
class ScenarioConfig:
    """Everything that determines one trajectory."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    fault: FaultConfig = field(default_factory=FaultConfig)
    prepush: PrepushConfig = field(default_factory=PrepushConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)  # group sensors=ideal|realistic


# ----------------------------------------------------------------------------- the diagram

@dataclass
class Trajectory:
    """One simulated trajectory: its summary row and its samples table."""

    fell: bool
    t_fall: float
    heel_lift: bool
    toe_lift: bool
    cause: str
    samples: pd.DataFrame
    simulator: Simulator

    def summary_line(self) -> str:
        t_fall = f"{self.t_fall:.3f} s ({self.cause})" if self.fell else "-"
        return f"fell={self.fell} t_fall={t_fall} heel_lift={self.heel_lift} toe_lift={self.toe_lift}"


def tuned_gains(c: ControllerConfig) -> Gains:
    """The controller's gains as :func:`falldet.robots.gains.similar_gains` carries them to another robot."""
    return Gains(tuple(c.kp), tuple(c.kd), c.d_com, c.k_foot, c.d_foot)


def fault_duration(fault) -> float:
    """The fault's duration: as configured, or the default of its type."""
    return DEFAULT_DURATION[fault.type] if fault.duration is None else float(fault.duration)


def validate(cfg: ScenarioConfig) -> None:
    """Reject settings that make no sense, with a message naming the setting.

    The choices (``fault.type``, ``plant.contact``, ``sim.method``) are enums, checked by
    OmegaConf when the config is composed; this checks the numbers.
    """
    checks = {
        "fault.duration": fault_duration(cfg.fault), "fault.onset": cfg.fault.onset,
        "prepush.duration": cfg.prepush.duration, "prepush.onset": cfg.prepush.onset, "sim.rtol": cfg.sim.rtol,
        "plant.damping": cfg.plant.damping, "plant.tangential_damping": cfg.plant.tangential_damping,
    }
    for key, value in checks.items():
        if value < 0:
            raise ConfigError(f"{key} must be >= 0, got {value}")
    positive = {"sim.t_final": cfg.sim.t_final, "sim.record_period": cfg.sim.record_period,
                "sim.max_step": cfg.sim.max_step, "sim.atol": cfg.sim.atol, "plant.friction": cfg.plant.friction,
                "plant.stiffness": cfg.plant.stiffness, "plant.tangential_stiffness": cfg.plant.tangential_stiffness}
    for key, value in positive.items():
        if not value > 0:
            raise ConfigError(f"{key} must be > 0, got {value}")
    for key in ("q_ref", "kp", "kd", "torque_limit"):
        values = list(getattr(cfg.controller, key))
        if len(values) != 3:
            raise ConfigError(f"controller.{key} needs 3 values (ankle, knee, hip), got {values}")
    if any(t <= 0 for t in cfg.controller.torque_limit):
        raise ConfigError(f"controller.torque_limit must be > 0, got {list(cfg.controller.torque_limit)}")
    if cfg.sensors.kind == "realistic":
        validate_sensors(cfg.sensors)


def pulses(cfg: ScenarioConfig) -> list[Pulse]:
    """The pre-push and the fault's pulses (intermittent: its first push, then the second at ``fault.onset``)."""
    out = [Pulse(float(cfg.prepush.magnitude), float(cfg.prepush.onset), float(cfg.prepush.duration))]
    f = cfg.fault
    if f.type == FaultType.intermittent:
        if f.first_onset < 0 or f.first_onset + fault_duration(f) > f.onset:
            raise ConfigError(f"fault.first_onset must be >= 0 and end (plus fault.duration {fault_duration(f)} s) "
                              f"before fault.onset {f.onset}, got {f.first_onset}")
        out.append(Pulse(float(f.first_magnitude), float(f.first_onset), fault_duration(f)))
    if f.type != "none":
        out.append(Pulse(float(f.magnitude), float(f.onset), fault_duration(f)))
    return out


def make_contact(cfg: ScenarioConfig) -> RigidContact | CompliantContact:
    p = cfg.plant
    if p.contact == "rigid":
        return RigidContact(friction=p.friction, baumgarte=p.baumgarte)
    return CompliantContact(stiffness=p.stiffness, damping=p.damping, tangential_stiffness=p.tangential_stiffness,
                            tangential_damping=p.tangential_damping, friction=p.friction)


def initial_configuration(cfg: ScenarioConfig, robot: Robot, contact: RigidContact | CompliantContact,
                          q0: np.ndarray | None = None) -> np.ndarray:
    """``q0``, by default the standing posture with the sole flat on z = 0; on the compliant ground a ``q0``
    with heel and toe on z = 0 is sunk to rest on the springs (rigid: it stands on the ground as it is)."""
    if q0 is None:
        q0 = standing_state(robot, np.asarray(cfg.controller.q_ref, dtype=float))
    q0 = np.asarray(q0, dtype=float)
    if isinstance(contact, CompliantContact):
        feet = FootDynamics(robot)
        feet.update(q0, np.zeros_like(q0), inertia=False)
        if np.all(np.abs(feet.pos[1::2]) < 1e-9):
            q0 = contact.rest_configuration(feet, q0)
    return q0


def controller_from_config(cfg: ScenarioConfig, robot: Robot, foot_pitch_ref: float = 0.0) -> PDController:
    """The standing controller of ``cfg.controller`` on the model ``robot`` (what the controller believes), its
    foot-flat term regulating the foot to ``foot_pitch_ref`` (rad)."""
    c = cfg.controller
    return PDController(robot, np.asarray(c.q_ref, dtype=float), np.asarray(c.kp), np.asarray(c.kd),
                        np.asarray(c.torque_limit), c.com_x_ref, c.k_com, c.d_com, c.k_foot, c.d_foot,
                        c.gravity_compensation, c.enabled, foot_pitch_ref=foot_pitch_ref)


def build(cfg: ScenarioConfig, robot: Robot | None = None, q0: np.ndarray | None = None,
          v0: np.ndarray | None = None, detector: FallDetector | None = None,
          controller_robot: Robot | None = None) -> Simulator:
    """Wire disturbance -> plant <- controller, plant -> monitor and logger (and ``detector``); a ready simulator.

    ``q0`` defaults to the standing posture with the sole flat on z = 0. On the compliant ground a
    ``q0`` with heel and toe on z = 0 is sunk to rest on the springs (:func:`initial_configuration`);
    any other ``q0`` starts as given.

    ``robot`` is the simulated robot; ``controller_robot`` the model the controller's gravity
    compensation and CoM feedback believe (default: the same). A data set with robot variation
    passes the nominal model here, as a real robot's controller knows only its URDF.

    With ``sensors.kind == realistic`` a :class:`Sensors` block reads the plant and feeds the
    logger's ``measurements`` input; it is added before the logger, so at an instant where
    both sample, the sensors sample first (the simulator runs a shared instant's events in block order).
    """
    validate(cfg)
    robot = robot or cfg.robot.load()
    contact = make_contact(cfg)
    standing = initial_configuration(cfg, robot, contact)
    q0 = standing if q0 is None else initial_configuration(cfg, robot, contact, q0)
    # ``rest``: the pitch the standing sole settles at on this ground, as an IMU zeroed at rest reads it, so the
    # standing posture is an exact equilibrium on the compliant ground too (``flat``: the ankle settles
    # k_foot * pitch / kp off its reference there)
    rest = cfg.controller.foot_pitch_reference == FootPitchReference.rest
    builder = DiagramBuilder()
    plant = builder.add(BipedPlant(robot, contact, q0, v0))
    controller = builder.add(controller_from_config(cfg, controller_robot or robot,
                                                    float(standing[2]) if rest else 0.0))
    disturbance = builder.add(Disturbance(pulses(cfg)))
    monitor = builder.add(FallMonitor(robot, cfg.monitor.lift_height, cfg.monitor.liftoff_height,
                                      cfg.monitor.stop_on_fall))
    sensors, logger = _add_recording(builder, cfg, plant)
    builder.connect(controller.output_port("tau"), plant.input_port("tau"))
    builder.connect(disturbance.output_port("f_ext"), plant.input_port("f_ext"))
    builder.connect(plant.output_port("state"), controller.input_port("state"))
    builder.connect(plant.output_port("state"), monitor.input_port("state"))
    for name in ("state", "contact_forces", "contact_mode"):
        builder.connect(plant.output_port(name), logger.input_port(name))
    builder.connect(controller.output_port("tau"), logger.input_port("tau"))
    builder.connect(disturbance.output_port("f_ext"), logger.input_port("f_ext"))
    if detector is not None:
        _add_detector(builder, detector, plant, sensors)
    diagram = builder.build()
    return Simulator(diagram, rtol=cfg.sim.rtol, atol=cfg.sim.atol, max_step=cfg.sim.max_step, method=cfg.sim.method)


def _add_recording(builder: DiagramBuilder, cfg: ScenarioConfig, plant: BipedPlant) -> tuple[Sensors | None, Logger]:
    """The sensors (with ``sensors.kind == realistic``, reading the plant) and the logger, in that block order."""
    sensors = None
    if cfg.sensors.kind == "realistic":
        sensors = builder.add(Sensors(cfg.sensors))
        builder.connect(plant.output_port("state"), sensors.input_port("state"))
        builder.connect(plant.output_port("contact_forces"), sensors.input_port("contact_forces"))
    logger = builder.add(Logger(cfg.sim.record_period, measured=sensors is not None))
    if sensors is not None:
        builder.connect(sensors.output_port("measurements"), logger.input_port("measurements"))
    return sensors, logger


def _add_detector(builder: DiagramBuilder, detector: FallDetector, plant: BipedPlant,
                  sensors: Sensors | None) -> None:
    """The online detector, reading the sensors' measurements or the plant's true signals."""
    builder.add(detector)
    if detector.measured:
        if sensors is None:
            raise ConfigError("the online detector reads measured signals, but sensors.kind is ideal: "
                              "use sensors=realistic")
        builder.connect(sensors.output_port("measurements"), detector.input_port("measurements"))
    else:
        for name in ("state", "contact_forces", "contact_mode"):
            builder.connect(plant.output_port(name), detector.input_port(name))


def simulate(cfg: ScenarioConfig, robot: Robot | None = None, detector: FallDetector | None = None,
             **initial) -> Trajectory:
    """Run one trajectory to ``sim.t_final`` or the fall (with an online ``detector`` block, if given)."""
    sim = build(cfg, robot, detector=detector, **initial)
    sim.initialize()
    sim.advance_to(float(cfg.sim.t_final))
    logger = sim.contexts["logger"]
    samples = pd.DataFrame(Logger.table(logger), columns=list(logger.system.columns))
    samples["contact_mode"] = samples["contact_mode"].astype(np.int8)
    state = sim.contexts["monitor"].discrete
    return Trajectory(state.fell, state.t_fall if state.fell else math.nan, state.heel_lift, state.toe_lift,
                      state.cause, samples, sim)
