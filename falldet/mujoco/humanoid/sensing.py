"""What a whole 3D humanoid measures (``sensors=realistic``): every joint's encoder and filtered rate, the IMU on
its link, each foot's 6-axis sensor, with the planar sensors' noise model (:mod:`falldet.sim.blocks.sensors`).

Sampled at every recorded sample (``sensors.period`` must be ``sim.record_period``) and published ``sensors.delay``
samples later (NaN before the first), the columns of :data:`falldet.schema.HUMANOID_MEASURED_COLUMNS` and then
``meas_q_<joint>``, ``meas_v_<joint>``:

- encoders: the true angle plus white noise, quantised to ``2 pi / 2**encoder_bits``; rates: their finite
  differences low-passed at ``velocity_cutoff`` Hz;
- the IMU: its orientation turned by a small rotation (a per-trajectory bias of ``imu_pitch_bias`` per axis that
  walks by ``imu_pitch_bias_walk``, plus white ``imu_pitch_noise``: an AHRS's attitude output); its angular rate in
  its frame with the gyro's bias, walk and noise (``imu_rate_*``); its specific force (acceleration minus gravity)
  in its frame plus ``imu_accel_noise``;
- each foot: the floor's force and moment on the sole plate, in the sole's frame about its centre, plus white noise
  (``force_noise``, ``torque_noise``) and a per-trajectory offset (``force_offset``, ``torque_offset``).

The noise is drawn from ``numpy.random.default_rng(sensors.seed)`` (a data set sets ``[dataset.seed, id, 2]``):
the per-trajectory draws first (IMU attitude and rate biases, the feet's offsets), then one normal vector per sample.
"""

from __future__ import annotations

import math

import numpy as np

from falldet.errors import ConfigError
from falldet.mujoco.humanoid.model import HumanoidModel
from falldet.mujoco.humanoid.push import torso_body
from falldet.mujoco.model import require_mujoco
from falldet.robots.reduce.humanoids import humanoid_spec, robots_dir
from falldet.robots.whole import SolePlate, WholeBody
from falldet.schema import FEET, HUMANOID_MEASURED_COLUMNS
from falldet.sim.blocks.sensors import SensorsConfig

#: The IMU's link of each whole robot (its URDF's): the G1's in its pelvis, the Talos's on its upper torso.
IMU_LINKS: dict[str, str] = {"g1": "imu_in_pelvis", "talos": "imu_link"}


def rotation_vector_matrix(vector: np.ndarray) -> np.ndarray:
    """The rotation matrix of a rotation vector (axis times angle, rad): Rodrigues' formula."""
    angle = float(np.linalg.norm(vector))
    if angle < 1e-12:
        return np.eye(3)
    k = vector / angle
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * cross + (1.0 - math.cos(angle)) * cross @ cross


def matrix_quaternion(rotation: np.ndarray) -> np.ndarray:
    """(x, y, z, w) of a rotation matrix, w >= 0."""
    mujoco = require_mujoco()
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation).ravel())
    quat = quat if quat[0] >= 0 else -quat
    return np.array([quat[1], quat[2], quat[3], quat[0]])


class WholeSensors:
    """The measurements of one trajectory, sample by sample (module doc)."""

    def __init__(self, humanoid: HumanoidModel, cfg: SensorsConfig, record_period: float) -> None:
        cfg.check()
        if abs(float(cfg.period) - record_period) > 1e-12:
            raise ConfigError(f"sensors.period={cfg.period} s: a whole robot measures at every recorded sample, "
                              f"sim.record_period={record_period} s; set them equal")
        self.mujoco = require_mujoco()
        self.humanoid, self.model = humanoid, humanoid.model
        imu = IMU_LINKS[humanoid.name]
        try:
            self.imu = self.model.body(imu).id
        except KeyError:
            raise ConfigError(f"robot '{humanoid.name}': its IMU link '{imu}' is not a body of the model") from None
        self.cfg, self.delay, self.period = cfg, int(cfg.delay), float(record_period)
        self.resolution = 2 * math.pi / 2 ** cfg.encoder_bits if cfg.encoder_bits > 0 else 0.0
        self.alpha = 1.0 - math.exp(-2 * math.pi * cfg.velocity_cutoff * self.period)
        self.rng = np.random.default_rng([int(s) for s in cfg.seed])
        nj, walk = self.model.nu, math.sqrt(self.period)
        self.attitude_bias = self.rng.standard_normal(3) * cfg.imu_pitch_bias
        self.rate_bias = self.rng.standard_normal(3) * cfg.imu_rate_bias
        offsets = [np.concatenate([self.rng.standard_normal(3) * cfg.force_offset,
                                   self.rng.standard_normal(3) * cfg.torque_offset]) for _ in FEET]
        self.offsets = np.concatenate(offsets)
        self.sigma = np.concatenate([
            np.full(nj, cfg.encoder_noise), np.full(3, cfg.imu_pitch_noise), np.full(3, cfg.imu_rate_noise),
            np.full(3, cfg.imu_accel_noise),
            *(np.concatenate([np.full(3, cfg.force_noise), np.full(3, cfg.torque_noise)]) for _ in FEET),
            np.full(3, cfg.imu_pitch_bias_walk * walk), np.full(3, cfg.imu_rate_bias_walk * walk)])
        self.previous: np.ndarray | None = None
        self.rates = np.zeros(nj)
        self.taken: list[np.ndarray] = []
        self._acceleration = np.zeros(6)

    @property
    def width(self) -> int:
        """Values per measurement."""
        return len(HUMANOID_MEASURED_COLUMNS) + 2 * self.model.nu

    def measure(self, data, wrenches: np.ndarray) -> np.ndarray:
        """Take the measurement of ``data``'s state (``mj_forward`` done) and the sole wrenches (2, 6: world axes,
        about the sole centres); return the row to publish now (the one taken ``delay`` samples ago, or NaN)."""
        mujoco, model, h, nj = self.mujoco, self.model, self.humanoid, self.model.nu
        noise = self.rng.standard_normal(self.sigma.size) * self.sigma
        encoders = data.qpos[h.qpos_index] + noise[:nj]
        if self.resolution > 0:
            encoders = self.resolution * np.round(encoders / self.resolution)
        if self.previous is not None:
            self.rates = self.rates + self.alpha * ((encoders - self.previous) / self.period - self.rates)
        self.previous = encoders
        k = nj
        rotation = data.xmat[self.imu].reshape(3, 3)
        attitude = rotation @ rotation_vector_matrix(self.attitude_bias + noise[k: k + 3])
        rate = rotation.T @ data.cvel[self.imu][:3] + self.rate_bias + noise[k + 3: k + 6]
        mujoco.mj_rnePostConstraint(model, data)
        mujoco.mj_objectAcceleration(model, data, mujoco.mjtObj.mjOBJ_BODY, self.imu, self._acceleration, 1)
        specific = self._acceleration[3:] + noise[k + 6: k + 9]  # MuJoCo's body acceleration carries -gravity
        feet = []
        for foot, geom in enumerate(h.soles):
            sole = data.geom_xmat[geom].reshape(3, 3)
            feet += [sole.T @ wrenches[foot, :3], sole.T @ wrenches[foot, 3:]]
        channels = np.concatenate(feet) + self.offsets + noise[k + 9: k + 9 + 12]
        self.attitude_bias = self.attitude_bias + noise[k + 21: k + 24]  # the biases walk after this sample
        self.rate_bias = self.rate_bias + noise[k + 24: k + 27]
        self.taken.append(np.concatenate([matrix_quaternion(attitude), rate, specific, channels, encoders,
                                          self.rates]))
        wanted = len(self.taken) - 1 - self.delay
        return self.taken[wanted] if wanted >= 0 else np.full(self.width, np.nan)


def whole_body(humanoid: HumanoidModel) -> WholeBody:
    """The body description a state estimate of this humanoid needs: its URDF, the sole plates in their feet's link
    frames (MuJoCo's body frames are the URDF's link frames), its IMU's and trunk's links."""
    model = humanoid.model
    soles = tuple(SolePlate(model.body(int(model.geom_bodyid[g])).name, tuple(float(x) for x in model.geom_pos[g]),
                            tuple(float(x) for x in model.geom_size[g])) for g in humanoid.soles)
    return WholeBody(humanoid.name, robots_dir() / humanoid_spec(humanoid.name).urdf, soles,
                     IMU_LINKS[humanoid.name], model.body(torso_body(model)).name)


def measured_columns(humanoid: HumanoidModel) -> list[str]:
    """The measured columns of this humanoid's samples table, in :class:`WholeSensors`' order."""
    names = [humanoid.model.joint(int(humanoid.model.actuator_trnid[a][0])).name for a in range(humanoid.model.nu)]
    return [*HUMANOID_MEASURED_COLUMNS, *(f"meas_q_{n}" for n in names), *(f"meas_v_{n}" for n in names)]


__all__ = ["IMU_LINKS", "WholeSensors", "whole_body", "matrix_quaternion", "measured_columns", "rotation_vector_matrix"]
