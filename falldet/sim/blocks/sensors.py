"""Sensors: what a real biped would measure, between the plant and the logger (``sensors=realistic``).

The block samples the plant every ``sensors.period`` s and publishes, one sample late
(``sensors.delay`` samples), the measurement vector of :data:`falldet.schema.MEASURED_COLUMNS`:

- joint encoders (ankle, knee, hip): the true angle plus white noise, quantised to the
  encoder's resolution (``2 pi / 2**encoder_bits``);
- joint rates: finite differences of consecutive encoder readings, low-passed by a
  first-order filter (cut-off ``velocity_cutoff`` Hz); never the true velocities;
- a torso IMU: pitch (the torso's absolute angle, ``foot_angle + ankle + knee + hip``) and
  pitch rate, each with white noise and a bias that starts from a per-trajectory draw and
  drifts as a random walk;
- heel and toe force sensors: the ground reaction on the foot in the *foot* frame
(:func:`falldet.robots.model.world_to_foot`)
  (``x`` tangential along the sole, ``z`` normal to it), plus white noise and a constant
  offset drawn per trajectory.

The noise comes from ``numpy.random.default_rng(sensors.seed)`` (the data set passes
``[dataset.seed, trajectory_id, 2]``); the generator, the IMU biases, the force offsets, the
filter state and the recent measurements all live in the context's discrete state.

Publishing: the simulator runs the publish events of a step on its interpolant in time
order, block order at a shared instant. The output is a function of time: at time ``t``
it is the measurement taken at sample ``floor(t / period) - delay``, looked up in a ring
buffer of recent samples. The block is added to the diagram before the logger, so at an
instant where both run it has sampled first. Before its first sample the output is NaN (nothing has been measured yet).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from falldet.checks import Checked
from falldet.errors import ConfigError, SimulationError
from falldet.robots.model import world_to_foot
from falldet.schema import CONTACT_FORCE_COLUMNS, FIRST_ACTUATED, MEASURED_COLUMNS, Q_NAMES
from falldet.sim.engine.framework import Context, System

#: Samples kept in the ring buffer: the block may run ahead of a reader by up to one integrator step.
RING_SIZE = 512
#: Samples' worth of noise drawn from the generator at once (the stream is the same for any trajectory length).
NOISE_BLOCK = 256
_NQ = len(Q_NAMES)
_NJ = _NQ - FIRST_ACTUATED
_FOOT_ANGLE = Q_NAMES.index("foot_angle")


class SensorKind(StrEnum):
    """``sensors.kind`` (group ``sensors=ideal|realistic``)."""

    ideal = "ideal"  # no sensor block: learning reads the true states (the paper's setting)
    realistic = "realistic"  # the Sensors block: features from measured signals only


@dataclass
class SensorsConfig(Checked):
    """The ``sensors`` group. The defaults are the ``realistic`` numbers (conf/sensors/realistic.yaml cites them).

    Noise levels are standard deviations of one sample, in SI units; a 0 switches the effect off.
    """

    kind: SensorKind = SensorKind.ideal
    # 33 Hz, at the logger's instants: each further sample costs a plant evaluation (docs/ARCHITECTURE.md)
    period: float = 0.03
    delay: int = 1  # samples between measurement and publication
    seed: list[int] = field(default_factory=lambda: [0, 0, 2])  # a data set sets [dataset.seed, trajectory_id, 2]
    encoder_bits: int = 17  # absolute joint encoder, 17 bit per turn; 0: no quantisation
    encoder_noise: float = 4.8e-5  # rad, about one count of a 17-bit encoder
    velocity_cutoff: float = 10.0  # Hz, first-order low-pass on the encoders' finite differences
    imu_pitch_noise: float = 1.0e-3  # rad (0.06 deg), AHRS attitude output noise
    imu_pitch_bias: float = 2.0e-3  # rad, initial pitch bias (alignment / mounting), per trajectory
    imu_pitch_bias_walk: float = 2.0e-4  # rad / sqrt(s), random walk of the pitch bias
    imu_rate_noise: float = 5.0e-4  # rad/s: noise density ~8.7e-5 rad/s/sqrt(Hz) over a ~30 Hz bandwidth
    imu_rate_bias: float = 1.0e-3  # rad/s, turn-on gyro bias, per trajectory
    imu_rate_bias_walk: float = 1.0e-4  # rad/s / sqrt(s), random walk of the gyro bias
    force_noise: float = 1.0  # N, per axis, strain-gauge load cell
    force_offset: float = 2.0  # N, per axis, zero offset left after taring, per trajectory
    # a whole 3D robot's further channels (robot.model=whole): the IMU's accelerometer and the feet's moments
    imu_accel_noise: float = 0.01  # m/s^2 per axis
    torque_noise: float = 0.05  # N m per axis, a 6-axis foot sensor's moments
    torque_offset: float = 0.1  # N m per axis, zero offset left after taring, per trajectory

    def check(self) -> None:
        """Reject sensor settings that make no sense, naming the setting."""
        if not self.period > 0:
            raise ConfigError(f"sensors.period must be > 0, got {self.period}")
        if self.delay < 0:
            raise ConfigError(f"sensors.delay must be >= 0 samples, got {self.delay}")
        if not 0 <= self.encoder_bits <= 40:
            raise ConfigError(f"sensors.encoder_bits must be in [0, 40] (0: no quantisation), got {self.encoder_bits}")
        if not self.velocity_cutoff > 0:
            raise ConfigError(f"sensors.velocity_cutoff must be > 0 Hz, got {self.velocity_cutoff}")
        for key in ("encoder_noise", "imu_pitch_noise", "imu_pitch_bias", "imu_pitch_bias_walk", "imu_rate_noise",
                    "imu_rate_bias", "imu_rate_bias_walk", "force_noise", "force_offset", "imu_accel_noise",
                    "torque_noise", "torque_offset"):
            value = getattr(self, key)
            if not value >= 0:
                raise ConfigError(f"sensors.{key} must be >= 0, got {value}")
        if len(self.seed) == 0 or any(int(s) < 0 for s in self.seed):
            raise ConfigError(f"sensors.seed must be a non-empty list of non-negative integers, got {list(self.seed)}")


@dataclass
class SensorState:
    """The block's discrete state: the noise generator, the drifting and constant errors, the filter, the samples.

    Plain Python floats where the block works sample by sample (cheaper than tiny arrays).
    """

    rng: np.random.Generator
    imu_bias: list[float]  # pitch bias (rad), rate bias (rad/s), now
    force_offset: list[float]  # per force channel (N), constant
    noise: list[list[float]] = field(default_factory=list)  # scaled normal draws, NOISE_BLOCK samples at a time
    cursor: int = 0  # next row of ``noise``
    last_sample: int = -1  # index of the last sample taken
    previous_encoders: list[float] = field(default_factory=lambda: [0.0] * _NJ)
    filtered_rates: list[float] = field(default_factory=lambda: [0.0] * _NJ)
    ring: np.ndarray = field(default_factory=lambda: np.full((RING_SIZE, len(MEASURED_COLUMNS)), np.nan))
    ring_index: np.ndarray = field(default_factory=lambda: np.full(RING_SIZE, -1, dtype=np.int64))


class Sensors(System):
    """Encoders, finite-difference joint rates, torso IMU and foot force sensors, published with a delay.

    Inputs ``state`` (q, v) and ``contact_forces`` (world frame, the plant's); output
    ``measurements`` (:data:`falldet.schema.MEASURED_COLUMNS`), not feedthrough (a function
    of time and the discrete state only).
    """

    def __init__(self, cfg: SensorsConfig, name: str = "sensors") -> None:
        super().__init__(name)
        cfg.check()
        self.period = float(cfg.period)
        self.delay = int(cfg.delay)
        self.seed = tuple(int(s) for s in cfg.seed)
        self.resolution = 2 * math.pi / 2 ** cfg.encoder_bits if cfg.encoder_bits > 0 else 0.0
        self.alpha = 1.0 - math.exp(-2 * math.pi * cfg.velocity_cutoff * self.period)
        # Per-sample standard deviations, in the order of the one normal draw a sample makes (see _sample).
        walk = math.sqrt(self.period)
        self.sigma = np.concatenate((
            np.full(_NJ, cfg.encoder_noise), [cfg.imu_pitch_noise, cfg.imu_rate_noise],
            np.full(len(CONTACT_FORCE_COLUMNS), cfg.force_noise),
            [cfg.imu_pitch_bias_walk * walk, cfg.imu_rate_bias_walk * walk],
        ))
        self.initial_bias_sigma = np.array([cfg.imu_pitch_bias, cfg.imu_rate_bias])
        self.offset_sigma = float(cfg.force_offset)
        self.state_port = self.declare_input_port("state", 2 * _NQ)
        self.forces_port = self.declare_input_port("contact_forces", len(CONTACT_FORCE_COLUMNS))
        self.declare_output_port("measurements", len(MEASURED_COLUMNS), self._calc_measurements, feedthrough=False)
        self.declare_periodic_event(self.period, self._sample)

    def initial_discrete_state(self) -> SensorState:
        rng = np.random.default_rng(list(self.seed))
        # Per-trajectory draws first, in a fixed order: IMU biases (pitch, rate), then the 4 force offsets.
        bias = rng.standard_normal(2) * self.initial_bias_sigma
        offset = rng.standard_normal(len(CONTACT_FORCE_COLUMNS)) * self.offset_sigma
        return SensorState(rng=rng, imu_bias=bias.tolist(), force_offset=offset.tolist())

    def _sample(self, ctx: Context) -> None:
        """Take one measurement at the current time (the simulator calls it every ``period``).

        Written for speed (it runs at every sample on the integrator's interpolant): scalar
        arithmetic on floats, the normal draws made NOISE_BLOCK samples at a time (row by
        row the same stream), one write into the ring buffer.
        """
        st: SensorState = ctx.discrete
        k = round(ctx.time / self.period)
        if st.cursor == len(st.noise):
            st.noise = (st.rng.standard_normal((NOISE_BLOCK, self.sigma.size)) * self.sigma).tolist()
            st.cursor = 0
        noise = st.noise[st.cursor]
        st.cursor += 1
        x = self.state_port.value(ctx).tolist()
        f_heel_x, f_heel_z, f_toe_x, f_toe_z = self.forces_port.value(ctx).tolist()
        encoders = [x[FIRST_ACTUATED + j] + noise[j] for j in range(_NJ)]
        res = self.resolution
        if res > 0:
            encoders = [res * round(e / res) for e in encoders]
        rates = st.filtered_rates
        if st.last_sample >= 0:
            alpha, period, previous = self.alpha, self.period, st.previous_encoders
            rates = [r + alpha * ((e - p) / period - r) for r, e, p in zip(rates, encoders, previous, strict=True)]
        st.filtered_rates = rates
        st.previous_encoders = encoders
        bias = st.imu_bias
        angle = x[_FOOT_ANGLE]
        c, s = math.cos(angle), math.sin(angle)
        heel_x, heel_z = world_to_foot(f_heel_x, f_heel_z, c, s)
        toe_x, toe_z = world_to_foot(f_toe_x, f_toe_z, c, s)
        off = st.force_offset
        n = _NJ
        row = [*encoders, *rates,
               sum(x[_FOOT_ANGLE:_NQ]) + bias[0] + noise[n],
               sum(x[_NQ + _FOOT_ANGLE:]) + bias[1] + noise[n + 1],
               heel_x + off[0] + noise[n + 2],
               heel_z + off[1] + noise[n + 3],
               toe_x + off[2] + noise[n + 4],
               toe_z + off[3] + noise[n + 5]]
        st.imu_bias = [bias[0] + noise[n + 6], bias[1] + noise[n + 7]]  # the bias walks after this sample
        slot = k % RING_SIZE
        st.ring[slot] = row
        st.ring_index[slot] = k
        st.last_sample = k

    def _calc_measurements(self, ctx: Context, out: np.ndarray) -> None:
        st: SensorState = ctx.discrete
        wanted = min(math.floor(ctx.time / self.period + 1e-9) - self.delay, st.last_sample)
        if wanted < 0:
            out[:] = np.nan  # nothing measured yet
            return
        slot = wanted % RING_SIZE
        if st.ring_index[slot] != wanted:
            raise SimulationError(f"{self.name}: measurement {wanted} (t = {ctx.time:.6g} s) is no longer buffered; "
                                  f"the block ran more than {RING_SIZE} samples ahead of its reader")
        out[:] = st.ring[slot]


__all__ = [
    "NOISE_BLOCK",
    "RING_SIZE",
    "SensorKind",
    "SensorState",
    "Sensors",
    "SensorsConfig",
]
