"""The Sensors block: noise statistics against the configured values, the one-sample delay, seeding,
and the sensors=ideal|realistic group (ideal leaves the samples table as it was)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.sensors import QUIET
from omegaconf import OmegaConf

from falldet.data.draws import draw_scenario
from falldet.data.faults import DatasetConfig, FaultDraw
from falldet.data.generate import dataset_key
from falldet.errors import ConfigError
from falldet.robots.model import to_foot_frame, to_world_frame
from falldet.schema import MEASURED_COLUMNS, SAMPLE_COLUMNS
from falldet.sim.blocks.sensors import Sensors, SensorsConfig
from falldet.sim.scenario import simulate

STATE = np.array([0.01, 0.002, 0.03, 0.05, -0.10, 0.05, 0.1, 0.0, 0.2, -0.3, 0.4, 0.5])
FORCES = np.array([-20.0, 500.0, -10.0, 250.0])


def column(name: str) -> int:
    return MEASURED_COLUMNS.index(name)


def run_block(cfg: SensorsConfig, n: int, state=STATE, forces=FORCES, states=None) -> np.ndarray:
    """Sample the block alone n times (inputs fixed, or ``states[k]`` at sample k); the published outputs (n, 12).

    Row k is what the block publishes at sample k + delay, i.e. the measurement taken at sample k.
    """
    block = Sensors(cfg)
    ctx = block.create_context()
    ctx.fix_input("contact_forces", forces)
    ctx.fix_input("state", state)
    event = block.periodic_events[0]
    out = np.empty((n, len(MEASURED_COLUMNS)))
    for k in range(n + cfg.delay):
        if states is not None and k < n:
            ctx.fix_input("state", states[k])
        ctx.time = k * cfg.period
        event.callback(ctx)
        if k >= cfg.delay:
            out[k - cfg.delay] = ctx.eval_output("measurements")
    return out


def test_encoder_error_is_noise_plus_quantisation() -> None:
    """std of the encoder error = sqrt(sigma^2 + q^2 / 12) within 3 %, readings on the encoder's grid."""
    cfg = SensorsConfig(kind="realistic", seed=[1, 2, 2])
    rng = np.random.default_rng(5)
    states = np.tile(STATE, (20000, 1))
    states[:, 3:6] = rng.uniform(-1, 1, (20000, 3))  # vary the angle so quantisation errors spread over a count
    out = run_block(cfg, len(states), states=states)
    error = out[:, :3] - states[:, 3:6]
    q = 2 * math.pi / 2**17
    expected = math.sqrt(cfg.encoder_noise**2 + q**2 / 12)
    assert np.std(error, axis=0) == pytest.approx(np.full(3, expected), rel=0.03)
    assert abs(np.mean(error)) < 3 * expected / math.sqrt(error.size)
    counts = out[:, :3] / q
    assert np.abs(counts - np.round(counts)).max() < 1e-6  # every reading a whole number of counts
    quiet = run_block(SensorsConfig(kind="realistic", **{**QUIET, "encoder_bits": 17}), 2000, states=states[:2000])
    assert np.abs(quiet[:, :3] - states[:2000, 3:6]).max() <= q / 2 + 1e-12  # quantisation alone: half a count


def test_joint_rates_come_from_encoder_differences_not_true_velocities() -> None:
    """A ramp in angle with zero true velocity input: the measured rate converges to the ramp's slope."""
    cfg = SensorsConfig(kind="realistic", **{**QUIET, "encoder_bits": 17}, velocity_cutoff=10.0)
    slope = np.array([0.5, -1.0, 2.0])
    n = 200
    states = np.tile(STATE, (n, 1))
    states[:, 6:] = 0.0  # true velocities say "still"
    states[:, 3:6] = STATE[3:6] + np.outer(np.arange(n) * cfg.period, slope)
    out = run_block(cfg, n, states=states)
    rates = out[:, 3:6]
    assert np.allclose(rates[-1], slope, rtol=1e-3)
    alpha = 1 - math.exp(-2 * math.pi * cfg.velocity_cutoff * cfg.period)
    assert np.allclose(rates[1], alpha * slope, rtol=1e-3)  # the first difference, once through the filter
    assert np.all(np.abs(rates[1:5]) < np.abs(slope))  # and the filter's lag


def test_imu_bias_random_walk_variance_grows_linearly() -> None:
    """Over many streams the pitch and rate bias variance at sample k is sigma0^2 + walk^2 k dt (within 15 %)."""
    cfg = SensorsConfig(kind="realistic", **{**QUIET, "imu_pitch_bias": 1e-3, "imu_pitch_bias_walk": 2e-3,
                                              "imu_rate_bias": 5e-4, "imu_rate_bias_walk": 1e-3})
    n_streams, n = 600, 120
    truth_pitch, truth_rate = STATE[2:6].sum(), STATE[8:].sum()
    errors = np.empty((n_streams, n, 2))
    for i in range(n_streams):
        cfg.seed = [11, i, 2]
        out = run_block(cfg, n)
        errors[i, :, 0] = out[:, column("meas_imu_pitch")] - truth_pitch
        errors[i, :, 1] = out[:, column("meas_imu_rate")] - truth_rate
    k = np.arange(n)
    variance = errors.var(axis=0)
    for axis, (sigma0, walk) in enumerate(((1e-3, 2e-3), (5e-4, 1e-3))):
        expected = sigma0**2 + walk**2 * k * cfg.period
        assert variance[[0, 30, 60, 119], axis] == pytest.approx(expected[[0, 30, 60, 119]], rel=0.15)
        slope = np.polyfit(k * cfg.period, variance[:, axis], 1)[0]
        assert slope == pytest.approx(walk**2, rel=0.15)
        increments = np.diff(errors[:, :, axis], axis=1)  # a walk: independent increments
        assert abs(np.corrcoef(increments[:, :-1].ravel(), increments[:, 1:].ravel())[0, 1]) < 0.03


def test_force_offset_is_constant_per_trajectory_and_drawn_with_the_configured_spread() -> None:
    cfg = SensorsConfig(kind="realistic", **{**QUIET, "force_offset": 2.0})
    expected = np.array(to_foot_frame(FORCES[0], FORCES[1], STATE[2]) + to_foot_frame(FORCES[2], FORCES[3], STATE[2]))
    offsets = []
    for i in range(2000):
        cfg.seed = [3, i, 2]
        out = run_block(cfg, 5)[:, column("meas_f_heel_x"):]
        assert np.ptp(out, axis=0).max() < 1e-9  # constant in time
        offsets.append(out[0] - expected)
    offsets = np.array(offsets)
    assert np.std(offsets, axis=0) == pytest.approx(np.full(4, 2.0), rel=0.05)
    assert np.abs(offsets.mean(axis=0)).max() < 3 * 2.0 / math.sqrt(len(offsets))
    noisy = SensorsConfig(kind="realistic", **{**QUIET, "force_noise": 1.5}, seed=[3, 0, 2])
    error = run_block(noisy, 5000)[:, column("meas_f_heel_x"):] - expected
    assert np.std(error, axis=0) == pytest.approx(np.full(4, 1.5), rel=0.04)


def test_force_frames_round_trip() -> None:
    x, z = to_foot_frame(3.0, 4.0, 0.7)
    assert np.allclose(to_world_frame(x, z, 0.7), (3.0, 4.0))
    # a vertical push on a foot tilted toe-down (positive angle) has a positive component along the sole
    assert to_foot_frame(0.0, 1.0, 0.3)[0] == pytest.approx(-math.sin(0.3))


def quiet_trajectory(make_cfg, **sensors):
    cfg = make_cfg(**{"fault.magnitude": 600.0, "fault.onset": 1.0, "sim.t_final": 2.0, "prepush.magnitude": 100.0})
    cfg.sensors = SensorsConfig(kind="realistic", **{**QUIET, **sensors})
    return simulate(cfg).samples


def test_delay_is_exactly_one_sample(make_cfg) -> None:
    """Noise off: what is logged at sample k is the truth at sample k-1, at the logger's period and at a faster one."""
    s = quiet_trajectory(make_cfg)  # sensors.period = sim.record_period = 0.03
    assert s[list(MEASURED_COLUMNS)].iloc[0].isna().all()  # nothing measured before the first sample
    prev = s.iloc[:-1].reset_index(drop=True)
    meas = s.iloc[1:].reset_index(drop=True)
    for j in ("ankle", "knee", "hip"):
        assert np.array_equal(meas[f"meas_{j}"], prev[j])
    pitch = prev[["foot_angle", "ankle", "knee", "hip"]].sum(axis=1)
    assert np.allclose(meas["meas_imu_pitch"], pitch, atol=1e-15)
    fx, fz = to_foot_frame(prev["f_toe_x"], prev["f_toe_z"], prev["foot_angle"])
    assert np.allclose(meas["meas_f_toe_x"], fx) and np.allclose(meas["meas_f_toe_z"], fz)
    assert not np.allclose(meas["meas_ankle"], meas["ankle"])  # the motion is large enough to see a sample
    # Sensors at 0.01 s, logged every 0.03 s: the value logged at t is the truth at t - 0.01 (logged at 0.01 s).
    fast = quiet_trajectory(make_cfg, period=0.01)
    fine = simulate(make_cfg(**{"fault.magnitude": 600.0, "fault.onset": 1.0, "sim.t_final": 2.0,
                                "prepush.magnitude": 100.0, "sim.record_period": 0.01})).samples
    truth = fine.set_index(np.round(fine["t"] / 0.01).astype(int))
    k = np.round(fast["t"].iloc[1:] / 0.01).astype(int) - 1
    assert np.allclose(fast["meas_knee"].iloc[1:].to_numpy(), truth.loc[k, "knee"].to_numpy(), atol=1e-12)


def test_same_seed_same_measurements_other_trajectory_other_noise(make_cfg) -> None:
    dataset = DatasetConfig()
    scenario = make_cfg(**{"sim.t_final": 1.0})
    scenario.sensors.kind = "realistic"
    draw = FaultDraw(trajectory_id=4, fault_type="abrupt", magnitude=300.0, onset=0.5, duration=0.075,
                     prepush_magnitude=50.0)
    other = FaultDraw(**{**draw.__dict__, "trajectory_id": 5})
    a, b = (simulate(draw_scenario(scenario, dataset, draw)).samples for _ in range(2))
    c = simulate(draw_scenario(scenario, dataset, other)).samples
    assert draw_scenario(scenario, dataset, draw).sensors.seed == [dataset.seed, 4, 2]
    assert a.equals(b)
    true_columns = list(SAMPLE_COLUMNS)
    assert a[true_columns].equals(c[true_columns])  # the same physics (same push)
    differs = (a[list(MEASURED_COLUMNS)] != c[list(MEASURED_COLUMNS)]).iloc[1:].mean()
    assert differs["meas_imu_pitch":].min() == 1.0  # every IMU and force reading differs
    assert differs[:"meas_v_hip"].min() > 0.5  # encoder readings (whole counts) mostly


def test_ideal_sensors_leave_the_samples_table_unchanged(make_cfg, compose_config) -> None:
    cfg = make_cfg(**{"sim.t_final": 0.5})
    assert cfg.sensors.kind == "ideal"
    assert tuple(simulate(cfg).samples.columns) == SAMPLE_COLUMNS
    cfg.sensors.kind = "realistic"
    assert tuple(simulate(cfg).samples.columns) == SAMPLE_COLUMNS + MEASURED_COLUMNS
    composed = OmegaConf.to_object(compose_config("sensors=realistic"))
    assert composed.sensors.kind == "realistic" and composed.scenario().sensors.period == 0.03
    assert OmegaConf.to_object(compose_config()).sensors.kind == "ideal"


@pytest.mark.parametrize("key,value", [("period", 0.0), ("delay", -1), ("encoder_noise", -1e-3),
                                       ("velocity_cutoff", 0.0), ("seed", []), ("encoder_bits", 64)])
def test_bad_sensor_settings_are_config_errors(make_cfg, key, value) -> None:
    cfg = make_cfg()
    cfg.sensors.kind = "realistic"
    setattr(cfg.sensors, key, value)
    with pytest.raises(ConfigError, match=f"sensors.{key}"):
        simulate(cfg)


def test_dataset_key_follows_only_the_sensor_settings_that_matter(make_cfg) -> None:
    dataset = DatasetConfig()
    ideal = dataset_key(make_cfg(), dataset)
    tuned = make_cfg()
    tuned.sensors.force_noise, tuned.sensors.seed = 5.0, [9]
    assert dataset_key(tuned, dataset) == ideal  # no sensor block: its settings change nothing
    realistic = make_cfg()
    realistic.sensors.kind = "realistic"
    key = dataset_key(realistic, dataset)
    assert key != ideal
    realistic.sensors.seed = [9]
    assert dataset_key(realistic, dataset) == key  # each trajectory's seed comes from the data set
    realistic.sensors.force_noise = 5.0
    assert dataset_key(realistic, dataset) != key
