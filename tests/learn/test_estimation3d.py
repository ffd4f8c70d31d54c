"""A whole robot's measurements and its state estimate: the sensors against physics at rest and against the
truth, and the estimate, with the noise switched off, against MuJoCo's own state (Talos's IMU sits above its
torso joints, G1's in its pelvis)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from falldet.learn.estimation3d import estimate_whole_states
from falldet.learn.features3d import compute_features_3d
from falldet.mujoco.humanoid.sensing import whole_body
from falldet.mujoco.humanoid.simulate import simulate_humanoid, standing_humanoid
from falldet.robots.config import RobotConfig, RobotModel
from falldet.schema import FEET
from falldet.sim.blocks.sensors import SensorKind, SensorsConfig
from falldet.sim.config import ScenarioConfig

NOISELESS = {key: 0.0 for key in ("encoder_noise", "imu_pitch_noise", "imu_pitch_bias", "imu_pitch_bias_walk",
                                  "imu_rate_noise", "imu_rate_bias", "imu_rate_bias_walk", "force_noise",
                                  "force_offset", "imu_accel_noise", "torque_noise", "torque_offset")}


def measured(name: str, magnitude: float, direction: float, **sensors) -> tuple:
    cfg = ScenarioConfig(robot=RobotConfig(name=name, model=RobotModel.whole),
                         sensors=SensorsConfig(kind=SensorKind.realistic, **sensors))
    cfg.fault.magnitude, cfg.fault.direction, cfg.fault.onset, cfg.sim.t_final = magnitude, direction, 1.0, 3.0
    samples = simulate_humanoid(cfg).samples.assign(trajectory_id=0)
    return samples, whole_body(standing_humanoid(name)[0])


@pytest.fixture(scope="module")
def g1_noisy():
    return measured("g1", 0.0, 0.0)


def test_at_rest_the_sensors_read_gravity_and_the_weight(g1_noisy) -> None:
    samples, _ = g1_noisy
    rest = samples.iloc[5:30]
    quat = rest[[f"meas_imu_q{a}" for a in "xyzw"]].to_numpy()
    specific = rest[["meas_imu_ax", "meas_imu_ay", "meas_imu_az"]].to_numpy()
    up = np.array([pin.Quaternion(q).toRotationMatrix() @ a for q, a in zip(quat, specific, strict=True)])
    # an accelerometer at rest reads +g (turned by the measured attitude: its bias, a few mrad, tilts it)
    np.testing.assert_allclose(np.linalg.norm(specific, axis=1).mean(), 9.81, atol=0.02)
    np.testing.assert_allclose(up.mean(axis=0), [0.0, 0.0, 9.81], atol=0.1)
    assert np.abs(rest[["meas_imu_wx", "meas_imu_wy", "meas_imu_wz"]].to_numpy()).max() < 5e-3  # bias and noise
    weight = standing_humanoid("g1")[0].mass * 9.81
    load = sum(rest[f"meas_{foot}_fz"] for foot in FEET)  # the sole frame's z is the floor normal at rest
    assert abs(load.mean() - weight) < 8.0  # offsets 2 N per axis and foot, noise 1 N
    joints = [c[len("meas_q_"):] for c in samples.columns if c.startswith("meas_q_")]
    error = rest[[f"meas_q_{j}" for j in joints]].to_numpy() - samples.iloc[4:29][[f"q_{j}" for j in joints]].to_numpy()
    assert np.abs(error).max() < 6 * 4.8e-5 + 2 * np.pi / 2 ** 17  # one sample late: noise and one count


def test_a_measurement_is_published_delay_samples_late(g1_noisy) -> None:
    late = g1_noisy[0]
    now, _ = measured("g1", 0.0, 0.0, delay=0)
    columns = [c for c in late.columns if c.startswith("meas_")]
    assert late[columns].iloc[0].isna().all()
    np.testing.assert_array_equal(late[columns].iloc[1:].to_numpy(), now[columns].iloc[:-1].to_numpy())


@pytest.mark.parametrize("name,magnitude", [("g1", 40.0), ("talos", 150.0)])
def test_without_noise_the_estimate_is_the_true_state(name, magnitude) -> None:
    """A push that lifts no foot from 30 degrees: the estimated CoM (against the soles: the absolute position is
    the odometry's own), its velocity, the trunk and the features as the truth, though the IMU is not on the base.
    The joint rates are the encoders' backward differences (no filter here), half a sample late: the CoM
    velocity's error peaks at the push's edges (about the push's whole velocity change, 0.12 m/s on Talos) and its
    median is below 5 mm/s."""
    samples, body = measured(name, magnitude, 30.0, delay=0, encoder_bits=0, velocity_cutoff=1e6, **NOISELESS)
    estimate = estimate_whole_states(samples, body)
    moving = samples["t"] > 0.5
    assert samples.loc[moving, "vcom_y"].abs().max() > 0.01  # pushed: not a robot at rest
    for axis in "xy":
        relative = {name: table[f"com_{axis}"] - table[f"left_c0_{axis}"] for name, table in
                    (("truth", samples), ("estimate", estimate))}
        assert (relative["estimate"] - relative["truth"])[moving].abs().max() < 1e-3, axis
        error = (estimate[f"vcom_{axis}"] - samples[f"vcom_{axis}"])[moving].abs()
        assert error.max() < 0.15 and error.median() < 5e-3, axis
    assert (estimate["com_z"] - samples["com_z"])[moving].std() < 1e-3  # the height: a constant offset (sinking)
    trunk = [f"trunk_q{a}" for a in "xyzw"]
    sign = np.sign((estimate[trunk].to_numpy() * samples[trunk].to_numpy()).sum(axis=1))[:, None]
    assert np.abs(estimate[trunk].to_numpy() * sign - samples[trunk].to_numpy())[moving].max() < 1e-6
    truth, estimated = compute_features_3d(samples), compute_features_3d(estimate)
    for column in ("com_to_edge", "trunk_roll", "trunk_pitch"):
        assert (truth[column] - estimated[column])[moving].abs().max() < 2e-3, column


def test_without_measurements_it_says_so() -> None:
    samples, body = measured("g1", 0.0, 0.0)
    with pytest.raises(Exception, match="needs its measured columns"):
        estimate_whole_states(samples.drop(columns=["meas_imu_qx"]), body)
    assert replace(body, imu_link="no_such_link").imu_link == "no_such_link"


def test_the_features_of_an_estimate_are_missing_only_before_the_first_measurement(g1_noisy) -> None:
    samples, body = g1_noisy
    features = compute_features_3d(estimate_whole_states(samples, body))
    assert features.iloc[0].drop(["trajectory_id", "t"]).isna().all()  # sensors.delay: nothing published at t = 0
    assert not features.iloc[1:].isna().any().any()
