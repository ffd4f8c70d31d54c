"""One trajectory in MuJoCo: falldet's scenario (controller, pushes, sensors, fall check) around ``mj_step``.

The control loop runs in Python at ``mujoco.timestep`` (1 ms): ``mj_step1`` (kinematics and
collisions at the current state), then falldet's own blocks evaluated outside any diagram
on that state (the :class:`~falldet.sim.blocks.controller.PDController` torque, the
:class:`~falldet.sim.blocks.monitor.FallMonitor`'s witness functions, the
:class:`~falldet.sim.blocks.sensors.Sensors` block's sampling), the torque and the push set and
held over the step (zero-order hold), then ``mj_step2`` (constraint solve, integration).
The push of each step is the mean of falldet's pulses over that step, so every push
delivers falldet's impulse whatever its onset. Witness crossings between two steps are
located by linear interpolation of the witness values.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pandas as pd

from falldet.checks import check_all
from falldet.errors import ConfigError, SimulationError
from falldet.mujoco.config import MujocoConfig
from falldet.mujoco.model import MujocoModel, compile_model, require_mujoco
from falldet.robots.model import Robot, standing_state
from falldet.schema import MEASURED_COLUMNS, SAMPLE_COLUMNS, ContactMode
from falldet.sim.blocks.controller import PDController
from falldet.sim.blocks.disturbance import Pulse
from falldet.sim.blocks.monitor import LINK_POINTS, FallMonitor, MonitorState
from falldet.sim.blocks.sensors import Sensors
from falldet.sim.config import FootPitchReference, ScenarioConfig
from falldet.sim.scenario import controller_from_config, pulses
from falldet.sim.trajectory import SimulateFn, Trajectory


def make_controller(cfg: ScenarioConfig, robot: Robot) -> PDController:
    """falldet's standing controller for ``cfg.controller`` on the model ``robot`` (what the controller believes)."""
    reference = cfg.controller.foot_pitch_reference
    if reference != FootPitchReference.flat:
        raise ConfigError(f"controller.foot_pitch_reference={reference} is for falldet's own grounds; "
                          "the MuJoCo source regulates the foot to level (flat)")
    return controller_from_config(cfg, robot)


def step_force(windows: list[Pulse], t: float, dt: float) -> float:
    """The mean over [t, t + dt) of the pulses' horizontal force (N): each pulse's impulse is kept exactly."""
    total = 0.0
    for p in windows:
        overlap = min(t + dt, p.onset + p.duration) - max(t, p.onset)
        if overlap > 0:
            total += p.magnitude * overlap / dt
    return total


def ticks(period: float, dt: float, name: str) -> int:
    """``period`` in steps of ``dt``; a period that is not a whole number of steps is a ConfigError."""
    n = round(period / dt)
    if n < 1 or abs(n * dt - period) > 1e-9 * max(1.0, period):
        raise ConfigError(f"{name} = {period} s must be a whole multiple of mujoco.timestep = {dt} s")
    return n


class ContactReader:
    """Heel and toe ground reactions on the foot (world frame, N) from ``mj_contactForce``, and the contact mode."""

    def __init__(self, mm: MujocoModel) -> None:
        self.mujoco = require_mujoco()
        self.model = mm.model
        self.floor = mm.geom_ids["floor"]
        self.points = (mm.geom_ids["heel"], mm.geom_ids["toe"])
        self._wrench = np.zeros(6)

    def read(self, data) -> tuple[list[float], int]:
        """``([f_heel_x, f_heel_z, f_toe_x, f_toe_z], contact_mode)`` after ``mj_step2`` (the step's forces)."""
        forces = [0.0, 0.0, 0.0, 0.0]
        touching = [False, False]
        for i in range(data.ncon):
            contact = data.contact[i]
            geoms = (int(contact.geom[0]), int(contact.geom[1]))
            if self.floor not in geoms:
                continue
            point = geoms[1] if geoms[0] == self.floor else geoms[0]
            if point not in self.points:
                continue
            self.mujoco.mj_contactForce(self.model, data, i, self._wrench)
            # the contact frame's rows are its axes (normal first); the force is the one geom[0] exerts on geom[1]
            world = np.asarray(contact.frame).reshape(3, 3).T @ self._wrench[:3]
            if geoms[1] != point:
                world = -world
            j = self.points.index(point)
            forces[2 * j] += float(world[0])
            forces[2 * j + 1] += float(world[2])
            touching[j] = touching[j] or self._wrench[0] > 0
        return forces, int(ContactMode.of_contacts(*touching))


def settle(mm: MujocoModel, data, controller: PDController, seconds: float) -> None:
    """Let the robot come to rest on the soft ground under its controller, then restart time and foot_x at 0."""
    mujoco = require_mujoco()
    ctx = controller.create_context()
    x = ctx.inputs[controller.state_port.index]
    nq = mm.model.nq
    for _ in range(round(seconds / mm.model.opt.timestep)):
        mujoco.mj_step1(mm.model, data)
        x[:nq], x[nq:] = data.qpos, data.qvel
        data.ctrl[:] = ctx.eval_output("tau")
        mujoco.mj_step2(mm.model, data)
    data.qpos[0] = 0.0
    data.time = 0.0


class FallCheck:
    """falldet's fall check on MuJoCo's sites: the FallMonitor's witness values, crossings handled by its handler.

    The values are :class:`~falldet.sim.blocks.monitor.FallMonitor`'s (link points' heights, the foot's lift-off
    margin, the heel and toe lift margins, in its witness order), read from the sites ``mj_step1`` has
    placed, which are Pinocchio's frames to round-off (tests/mujoco/test_mujoco_source.py checks both against
    the monitor's own witness function); a falling zero crossing between two steps is located by linear
    interpolation and the monitor's handler records it (fall, its time and cause; heel or toe lift).
    """

    def __init__(self, monitor: FallMonitor, mm: MujocoModel) -> None:
        self.monitor = monitor
        self.ctx = monitor.create_context()
        self.witness = monitor.witnesses[0]
        names = tuple(f"{n}_ground" for n in LINK_POINTS) + ("foot_liftoff", "heel_lift", "toe_lift")
        if self.witness.names != names:
            raise SimulationError(f"FallMonitor's witnesses {self.witness.names} are not the expected {names}")
        self.links = [mm.site_ids[n] for n in LINK_POINTS]
        self.heel, self.toe = mm.site_ids["heel"], mm.site_ids["toe"]
        self.lift, self.liftoff = monitor.lift_height, monitor.liftoff_height
        self.previous: list[float] = []
        self.t_previous = 0.0

    @property
    def state(self) -> MonitorState:
        return self.ctx.discrete

    def values(self, data) -> list[float]:
        """The witness values at MuJoCo's current kinematics (after ``mj_step1``)."""
        z = data.site_xpos[:, 2].tolist()
        heel, toe = z[self.heel], z[self.toe]
        return [*(z[i] for i in self.links), self.liftoff - min(heel, toe), self.lift - heel, self.lift - toe]

    def check(self, t: float, data) -> bool:
        """Run the handler of each crossing since the last check, in time order; True if the run must stop."""
        values, prev = self.values(data), self.previous
        crossings = [(self.t_previous + (t - self.t_previous) * p / (p - v), i)
                     for i, (p, v) in enumerate(zip(prev, values, strict=False)) if p > 0 >= v]
        for t_cross, i in sorted(crossings):
            self.ctx.time = t_cross
            self.witness.handler(self.ctx, self.witness.names[i])
            if self.ctx.stop_requested:
                return True
        self.previous, self.t_previous = values, t
        return False


def simulate_mujoco(cfg: ScenarioConfig, robot: Robot | None = None, *, settings: MujocoConfig | None = None,
                    q0: np.ndarray | None = None, controller_robot: Robot | None = None) -> Trajectory:
    """Run ``cfg``'s scenario in MuJoCo to ``sim.t_final`` or the fall (arguments as falldet's ``simulate``)."""
    mujoco = require_mujoco()
    check_all(cfg)
    settings = settings or MujocoConfig()
    robot = robot or cfg.robot.load()
    mm = compile_model(robot, float(cfg.plant.friction), settings)
    model, dt = mm.model, mm.model.opt.timestep
    data = mujoco.MjData(model)
    data.qpos[:] = standing_state(robot, np.asarray(cfg.controller.q_ref, dtype=float)) if q0 is None else q0
    controller = make_controller(cfg, controller_robot or robot)
    settle(mm, data, controller, settings.settle_time)
    loop = _Loop(cfg, mm, data, controller, robot)
    return loop.run(ticks(cfg.sim.record_period, dt, "sim.record_period"), round(float(cfg.sim.t_final) / dt))


def mujoco_simulate_fn(settings: MujocoConfig) -> SimulateFn:
    """:func:`simulate_mujoco` with ``settings`` bound: the SimulateFn data generation and calibration take (a
    partial of a module-level function, so it pickles to the workers and the data set key records the settings)."""
    return functools.partial(simulate_mujoco, settings=settings)


class _Loop:
    """The state of one run: MuJoCo's data, the blocks' contexts, the recorded rows."""

    def __init__(self, cfg: ScenarioConfig, mm: MujocoModel, data, controller: PDController, robot: Robot) -> None:
        self.mujoco = require_mujoco()
        self.mm, self.data, self.dt = mm, data, mm.model.opt.timestep
        self.controller = controller
        self.ctrl_ctx = controller.create_context()
        self.x = self.ctrl_ctx.inputs[controller.state_port.index]
        self.pulses = [p for p in pulses(cfg) if p.duration > 0 and p.magnitude != 0]
        m = cfg.monitor
        self.monitor = FallCheck(FallMonitor(robot, m.lift_height, m.liftoff_height, m.stop_on_fall), mm)
        self.contacts = ContactReader(mm)
        self.sensors = Sensors(cfg.sensors) if cfg.sensors.kind == "realistic" else None
        if self.sensors is not None:
            self.sensor_every = ticks(cfg.sensors.period, self.dt, "sensors.period")
            self.sens_ctx = self.sensors.create_context()
            self.sample = self.sensors.periodic_events[0].callback
        self.push = np.zeros(3)
        self.pushed = False
        self.rows: list[list[float]] = []

    def _apply(self, t: float) -> None:
        """Torque and push for the step from ``t``, held over it."""
        data = self.data
        data.ctrl[:] = self.ctrl_ctx.eval_output("tau")
        force = step_force(self.pulses, t, self.dt)
        if force or self.pushed:
            data.qfrc_applied[:] = 0.0
            self.push[0] = force
            self.mujoco.mj_applyFT(self.mm.model, data, self.push, np.zeros(3),
                                   data.site_xpos[self.mm.site_ids["push"]], self.mm.torso_body, data.qfrc_applied)
        self.pushed = bool(force)

    def _f_ext(self, t: float) -> float:
        """The pulses' force at ``t`` (falldet's logged f_ext_x; the step applies its mean over the step)."""
        return sum(p.magnitude for p in self.pulses if p.onset <= t < p.onset + p.duration)

    def _measure(self, k: int, t: float, forces: list[float]) -> None:
        ctx = self.sens_ctx
        ctx.time = t
        ctx.inputs[self.sensors.state_port.index][:] = self.x
        ctx.inputs[self.sensors.forces_port.index][:] = forces
        self.sample(ctx)

    def run(self, record_every: int, n_steps: int) -> Trajectory:
        mujoco, model, data, x, nq = self.mujoco, self.mm.model, self.data, self.x, self.mm.model.nq
        stopped = False
        for k in range(n_steps + 1):
            t = k * self.dt
            mujoco.mj_step1(model, data)
            x[:nq], x[nq:] = data.qpos, data.qvel
            if self.monitor.check(t, data):
                stopped = True
                break
            self._apply(t)
            mujoco.mj_step2(model, data)
            record = k % record_every == 0
            measure = self.sensors is not None and k % self.sensor_every == 0
            if record or measure:
                if not math.isfinite(float(x.sum())) or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                    raise SimulationError(f"MuJoCo's state diverged at t = {t:.4f} s")
                forces, mode = self.contacts.read(data)
            if measure:
                self._measure(k, t, forces)
            if record:
                row = [t, *x, *self.ctrl_ctx.outputs[0], self._f_ext(t), 0.0, *forces, mode]
                if self.sensors is not None:
                    self.sens_ctx.time = t  # the measurement published at t (taken sensors.delay samples earlier)
                    row.extend(self.sens_ctx.eval_output("measurements"))
                self.rows.append(row)
        state = self.monitor.state
        columns = list(SAMPLE_COLUMNS) + (list(MEASURED_COLUMNS) if self.sensors is not None else [])
        samples = pd.DataFrame(self.rows, columns=columns)
        samples["contact_mode"] = samples["contact_mode"].astype(np.int8)
        return Trajectory(state.fell, state.t_fall if state.fell else math.nan, state.heel_lift,
                          state.toe_lift, state.cause, samples, steps=k + (0 if stopped else 1))


__all__ = ["ContactReader", "FallCheck", "make_controller", "mujoco_simulate_fn", "settle", "simulate_mujoco",
           "step_force", "ticks"]
