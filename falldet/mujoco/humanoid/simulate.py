"""One trajectory of a whole 3D humanoid: falldet's scenario (its pushes, horizon and record period) in MuJoCo.

The :class:`~falldet.sim.trajectory.SimulateFn` of ``robot.model=whole``, so that data generation draws, chunks,
caches and resumes the whole robots' data sets by the same path as the planar ones. The robot
(:func:`~falldet.mujoco.humanoid.model.build_humanoid`, once per worker) starts at rest on the floor
(:func:`~falldet.mujoco.humanoid.support.settled_state`) under the standing controller; the pre-push and the fault
(abrupt, incipient or intermittent, :func:`falldet.sim.scenario.pulses`) push the torso's CoM horizontally at the
azimuth ``fault.direction`` (degrees, 0 forward, 90 to the robot's left), each step's force the mean of the pulses
over that step (every push delivers its impulse whatever its onset). A fall is the first floor contact of a
geom other than the soles; the run stops there (``monitor.stop_on_fall``). Every ``sim.record_period`` the
state is recorded in the 3D samples schema (:data:`falldet.schema.HUMANOID_SAMPLE_COLUMNS`, then every joint's
``q_``, ``v_``, ``tau_`` columns): the truth, from MuJoCo's own kinematics; with ``sensors=realistic`` what the
robot measures follows (:mod:`falldet.mujoco.humanoid.sensing`).

A heel (toe) lift is a sole's two rear (front) bottom corners both above their resting height by
``monitor.lift_height``, at a recorded sample.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pandas as pd

from falldet.errors import ConfigError
from falldet.mujoco.humanoid.model import HumanoidModel, build_humanoid
from falldet.mujoco.humanoid.push import apply_push, fall_of, floor_contact, torso_body
from falldet.mujoco.humanoid.sensing import WholeSensors, measured_columns
from falldet.mujoco.humanoid.support import settled_state, step_controlled
from falldet.mujoco.model import require_mujoco
from falldet.mujoco.simulate import step_force, ticks
from falldet.schema import FEET, HUMANOID_SAMPLE_COLUMNS
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import pulses
from falldet.sim.trajectory import Trajectory

#: s: the standing controller's feed-forward period (support.step_controlled)
SUPPORT_PERIOD = 0.02
#: s: the start's settling under the controller (support.settled_state)
SETTLE_TIME = 1.0


@functools.lru_cache(maxsize=2)
def standing_humanoid(name: str) -> tuple[HumanoidModel, np.ndarray]:
    """The humanoid ``name`` and its settled ``qpos`` at rest, built once per process (a data set's worker)."""
    humanoid = build_humanoid(name)
    return humanoid, settled_state(humanoid, SETTLE_TIME, support_period=SUPPORT_PERIOD)


def joint_columns(humanoid: HumanoidModel) -> list[str]:
    """``q_<joint>``, ``v_<joint>``, ``tau_<joint>`` of every actuated joint, in actuator order."""
    names = [humanoid.model.joint(int(humanoid.model.actuator_trnid[a][0])).name for a in range(humanoid.model.nu)]
    return [f"{kind}_{name}" for kind in ("q", "v", "tau") for name in names]


def sample_columns(humanoid: HumanoidModel) -> list[str]:
    """The columns of this humanoid's samples table (the trajectory id aside)."""
    return [*HUMANOID_SAMPLE_COLUMNS, *joint_columns(humanoid)]


class Recorder:
    """Reads one sample of the 3D samples schema from MuJoCo's data (after ``mj_forward`` or a step)."""

    def __init__(self, humanoid: HumanoidModel, sensors: WholeSensors | None = None) -> None:
        self.mujoco = require_mujoco()
        self.sensors = sensors
        self.humanoid, self.model = humanoid, humanoid.model
        self.torso = torso_body(self.model)
        self.floor = self.model.geom("floor").id
        half = [self.model.geom_size[g] for g in humanoid.soles]
        #: each sole's bottom corners in its geom frame, counter-clockwise from above from the rear right
        self.corners = [np.array([[-h[0], -h[1], -h[2]], [h[0], -h[1], -h[2]], [h[0], h[1], -h[2]],
                                  [-h[0], h[1], -h[2]]]) for h in half]
        self._force = np.zeros(6)
        self.rows: list[np.ndarray] = []

    def sole_corners(self, data, foot: int) -> np.ndarray:
        """The foot's four bottom sole corners in the world (4, 3)."""
        geom = self.humanoid.soles[foot]
        return data.geom_xpos[geom] + self.corners[foot] @ data.geom_xmat[geom].reshape(3, 3).T

    def wrenches(self, data) -> np.ndarray:
        """(2, 6): the floor's force and moment (about the sole plate's centre) on each sole, world axes."""
        out = np.zeros((2, 6))
        for i in range(data.ncon):
            contact = data.contact[i]
            pair = (int(contact.geom1), int(contact.geom2))
            if self.floor not in pair:
                continue
            other = pair[1] if pair[0] == self.floor else pair[0]
            if other not in self.humanoid.soles:
                continue
            foot = self.humanoid.soles.index(other)
            self.mujoco.mj_contactForce(self.model, data, i, self._force)
            force = np.asarray(contact.frame).reshape(3, 3).T @ self._force[:3]  # geom1 on geom2, world axes
            if pair[1] != other:
                force = -force
            arm = contact.pos - data.geom_xpos[other]
            out[foot, :3] += force
            out[foot, 3:] += (arm[1] * force[2] - arm[2] * force[1], arm[2] * force[0] - arm[0] * force[2],
                              arm[0] * force[1] - arm[1] * force[0])
        return out

    def record(self, data, push: np.ndarray) -> list[np.ndarray]:
        """Append the sample of ``data``'s state: ``mj_forward`` first, so every quantity is of this state (a step
        leaves the kinematics of the state before it); it does not change the trajectory. Returns each sole's world
        corners (4, 3)."""
        mujoco, model, h = self.mujoco, self.model, self.humanoid
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        rotation = data.xmat[1].reshape(3, 3)
        quat = data.qpos[3:7]  # MuJoCo's (w, x, y, z)
        trunk = data.xquat[self.torso]
        wrench = self.wrenches(data)
        corners = [self.sole_corners(data, foot) for foot in range(len(FEET))]
        feet = [np.concatenate([wrench[foot], [float(wrench[foot, 2] > 0.0)], corners[foot][:, :2].ravel()])
                for foot in range(len(FEET))]
        self.rows.append(np.concatenate([
            [data.time], data.qpos[:3], quat[1:], quat[:1], data.qvel[:3], rotation @ data.qvel[3:6],
            data.subtree_com[0], data.subtree_linvel[0], data.subtree_angmom[0],
            trunk[1:], trunk[:1], data.cvel[self.torso][:3], push[:2], *feet,
            data.qpos[h.qpos_index], data.qvel[h.dof_index], data.actuator_force,
            *([] if self.sensors is None else [self.sensors.measure(data, wrench)])]))
        return corners

    def table(self) -> pd.DataFrame:
        columns = sample_columns(self.humanoid)
        if self.sensors is not None:
            columns += measured_columns(self.humanoid)
        return pd.DataFrame(np.array(self.rows), columns=columns)


def _check(cfg: ScenarioConfig, q0) -> None:
    if not cfg.robot.whole:
        raise ConfigError(f"the whole-robot simulation needs robot.model=whole, got robot.model={cfg.robot.model}")
    if q0 is not None:
        raise ConfigError("a whole 3D robot starts at rest from its own posture: robot variation (q0) is not "
                          "supported for robot.model=whole (variability=none)")


def simulate_humanoid(cfg: ScenarioConfig, robot=None, *, q0: np.ndarray | None = None,
                      controller_robot=None) -> Trajectory:
    """Run ``cfg``'s pushes on the whole robot ``cfg.robot.name`` to ``sim.t_final`` or the fall (module doc).

    ``robot`` and ``controller_robot`` (the planar reduction the data path loads) are not used: the whole robot is
    built from its own URDF."""
    cfg.check()
    _check(cfg, q0)
    mujoco = require_mujoco()
    humanoid, start = standing_humanoid(str(cfg.robot.name))
    model = humanoid.model
    dt = model.opt.timestep
    data = mujoco.MjData(model)
    data.qpos[:] = start
    mujoco.mj_forward(model, data)
    sensors = (WholeSensors(humanoid, cfg.sensors, float(cfg.sim.record_period))
               if cfg.sensors.kind == "realistic" else None)
    recorder = Recorder(humanoid, sensors)
    record_every = ticks(float(cfg.sim.record_period), dt, "sim.record_period")
    windows = [p for p in pulses(cfg, sign=1.0) if p.duration > 0 and p.magnitude != 0]
    angle = math.radians(float(cfg.fault.direction))
    direction = np.array([math.cos(angle), math.sin(angle), 0.0])
    body, floor = recorder.torso, recorder.floor
    rest = [recorder.sole_corners(data, foot)[:, 2].copy() for foot in range(len(FEET))]
    state = {"step": 0, "geom": -1, "heel": False, "toe": False}
    push = np.zeros(3)
    com0 = data.subtree_com[0].copy()
    lift_height = float(cfg.monitor.lift_height)

    def before_step(d) -> None:
        force = step_force(windows, d.time, dt)
        if force or push[0] or push[1]:  # a push, or the step after one: set the applied force
            push[:] = force * direction
            apply_push(d, body, push)
        if state["step"] % record_every == 0:
            for foot, corners in enumerate(recorder.record(d, push)):
                lift = corners[:, 2] - rest[foot] > lift_height
                state["heel"] |= bool(lift[0] and lift[3])
                state["toe"] |= bool(lift[1] and lift[2])
        state["step"] += 1

    def after_step(d) -> bool:
        geom = floor_contact(humanoid, d, floor)
        if geom is None or state["geom"] >= 0:
            return False
        state["geom"] = geom
        return bool(cfg.monitor.stop_on_fall)

    step_controlled(humanoid, data, float(cfg.sim.t_final) + 0.5 * dt, SUPPORT_PERIOD, before_step=before_step,
                    after_step=after_step)
    return _trajectory(model, data, state, recorder, com0, float(cfg.fault.direction))


def _trajectory(model, data, state: dict, recorder: Recorder, com0: np.ndarray, azimuth: float) -> Trajectory:
    """The run's Trajectory: its outcome (the first non-sole floor contact), samples and 3D trajectory columns."""
    fell = state["geom"] >= 0
    extra = {"azimuth": azimuth % 360.0, "fall_azimuth": math.nan, "fall_geom": ""}
    t_fall = math.nan
    if fell:
        t_fall = float(data.time)
        extra["fall_geom"], extra["fall_azimuth"] = fall_of(model, data, int(state["geom"]), com0)
    return Trajectory(fell, t_fall, state["heel"], state["toe"], extra["fall_geom"], recorder.table(),
                      steps=state["step"], extra_columns=extra)


__all__ = ["Recorder", "joint_columns", "sample_columns", "simulate_humanoid", "standing_humanoid"]
