"""The standing scenario's block diagram built from its config (:mod:`falldet.sim.config`), and one run of it."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from falldet.checks import check_all
from falldet.errors import ConfigError
from falldet.robots.model import Robot, standing_state
from falldet.schema import FaultType
from falldet.sim.blocks.controller import PDController
from falldet.sim.blocks.detector import FallDetector
from falldet.sim.blocks.disturbance import Disturbance, Pulse
from falldet.sim.blocks.logger import Logger
from falldet.sim.blocks.monitor import FallMonitor
from falldet.sim.blocks.plant import BipedPlant
from falldet.sim.blocks.sensors import Sensors
from falldet.sim.config import FootPitchReference, ScenarioConfig, direction_sign, fault_duration
from falldet.sim.contact.compliant import CompliantContact
from falldet.sim.contact.foot import FootDynamics
from falldet.sim.contact.rigid import RigidContact
from falldet.sim.engine.framework import DiagramBuilder
from falldet.sim.engine.simulator import Simulator
from falldet.sim.trajectory import Trajectory


def pulses(cfg: ScenarioConfig, sign: float | None = None) -> list[Pulse]:
    """The pre-push and the fault's pulses (intermittent: its first push, then the second at ``fault.onset``), each
    times ``sign`` (default: the planar sign of ``fault.direction``, -1 at 180; a 3D plant passes 1 and turns the
    force to the azimuth itself)."""
    sign = direction_sign(float(cfg.fault.direction)) if sign is None else sign
    out = [Pulse(sign * float(cfg.prepush.magnitude), float(cfg.prepush.onset), float(cfg.prepush.duration))]
    f = cfg.fault
    if f.type == FaultType.intermittent:
        if f.first_onset < 0 or f.first_onset + fault_duration(f) > f.onset:
            raise ConfigError(f"fault.first_onset must be >= 0 and end (plus fault.duration {fault_duration(f)} s) "
                              f"before fault.onset {f.onset}, got {f.first_onset}")
        out.append(Pulse(sign * float(f.first_magnitude), float(f.first_onset), fault_duration(f)))
    if f.type != "none":
        out.append(Pulse(sign * float(f.magnitude), float(f.onset), fault_duration(f)))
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
    check_all(cfg)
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
