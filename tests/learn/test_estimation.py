"""State estimation from measured signals: the contact mode against the simulator's, leg odometry against
the true state (noise off), the contact-Jacobian velocity against Pinocchio, and a sensors=realistic run."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from helpers.sensors import QUIET

import falldet.experiments.runs.pipeline as pipeline
from falldet.errors import ConfigError, DatasetError
from falldet.experiments.runs.pipeline import run_experiment, start_run
from falldet.learn.estimation import StreamingEstimator, contact_hysteresis, estimate_states
from falldet.learn.features import FEATURES_MAIN, SampleFeatures, compute_features
from falldet.robots.model import to_foot_frame
from falldet.schema import MEASURED_COLUMNS, Q_NAMES, ContactMode
from falldet.sim.blocks.detector import FallDetector
from falldet.sim.blocks.sensors import SensorsConfig
from falldet.sim.scenario import simulate

#: Pushes whose safe and falling trajectories lift the heel (forward) or the toe (backward).
PUSHES = (("abrupt", 550.0), ("abrupt", 700.0), ("abrupt", -400.0), ("abrupt", -600.0),
          ("incipient", 60.0), ("incipient", 75.0), ("incipient", -60.0))


def pushed(make_cfg, fault_type: str, magnitude: float, sensors: SensorsConfig, **sim):
    cfg = make_cfg(**{"fault.type": fault_type, "fault.magnitude": magnitude, "fault.onset": 2.5,
                      "prepush.magnitude": 100.0, "sim.t_final": 6.0, **{f"sim.{k}": v for k, v in sim.items()}})
    cfg.sensors = sensors
    trajectory = simulate(cfg)
    samples = trajectory.samples
    samples.insert(0, "trajectory_id", 0)
    return trajectory, samples


def away_from_switches(t: np.ndarray, mode: np.ndarray, margin: float = 0.03) -> np.ndarray:
    """Samples more than ``margin`` s from both ends of every logged interval in which the true mode changed."""
    keep = np.ones(len(t), dtype=bool)
    for k in np.flatnonzero(np.diff(mode) != 0):
        keep &= (t < t[k] - margin - 1e-9) | (t > t[k + 1] + margin + 1e-9)
    return keep


def test_contact_mode_estimate_agrees_with_the_simulator_away_from_switches(make_cfg, robot) -> None:
    """Realistic noise, offsets and delay: >= 99 % agreement on samples > 30 ms from a true switch."""
    agree, total, modes = 0, 0, set()
    for i, (fault_type, magnitude) in enumerate(PUSHES):
        _, samples = pushed(make_cfg, fault_type, magnitude, SensorsConfig(kind="realistic", seed=[21, i, 2]))
        estimate = estimate_states(samples.drop(columns=["contact_mode"]).assign(contact_mode=-1), robot)
        true_mode = samples["contact_mode"].to_numpy()
        keep = away_from_switches(samples["t"].to_numpy(), true_mode)
        agree += int((estimate["contact_mode"].to_numpy()[keep] == true_mode[keep]).sum())
        total += int(keep.sum())
        modes |= set(true_mode[keep].tolist())
    assert {int(ContactMode.FLAT), int(ContactMode.HEEL), int(ContactMode.TOE)} <= modes  # both lifts were seen
    assert agree / total >= 0.99, f"{agree}/{total}"


def test_odometry_recovers_the_state_when_the_sensors_are_exact(make_cfg, robot) -> None:
    """Noise, offsets, quantisation and delay off: positions and the position features match the truth to 1e-6
    (before any slip, away from switches and other events); velocities, being finite differences, to a few % of
    their range."""
    exact = SensorsConfig(kind="realistic", period=0.005, delay=0, velocity_cutoff=1e6, **QUIET)
    checked = 0
    for fault_type, magnitude in PUSHES[:4]:
        trajectory, samples = pushed(make_cfg, fault_type, magnitude, exact, record_period=0.005)
        true_features = compute_features(samples, robot)
        estimated = compute_features(estimate_states(samples, robot), robot)
        t = samples["t"].to_numpy()
        events = trajectory.simulator.stats.events
        slips = [te for te, name in events if name == "plant.friction_limit"]
        keep = away_from_switches(t, samples["contact_mode"].to_numpy()) & (t > 0) & (t < min(slips, default=99.0))
        for te, _ in events:  # impacts and joint stops make velocity jumps that a finite difference smears
            keep &= np.abs(t - te) > 0.03
        assert keep.sum() > 500
        checked += int(keep.sum())
        for name in ("foot_x", "foot_z", "foot_angle", "p_com_x", "toe_minus_com_x", "heel_minus_toe_x",
                     "heel_minus_toe_z", "p_heel_x", "p_toe_z", "torso_angle"):
            error = np.abs(estimated[name] - true_features[name]).to_numpy()[keep]
            assert error.max() < 1e-6, (fault_type, magnitude, name, error.max())  # the rigid contact's drift: 2e-7
        # A rate measured by finite differences is the mean over the last period: compare with that of the truth.
        for name in ("v_ankle", "v_knee", "v_hip"):
            mean_rate = 0.5 * (samples[name] + samples[name].shift(1)).to_numpy()
            error = np.abs(estimated[name].to_numpy() - mean_rate)[keep]
            assert error.max() < 0.01 * np.ptp(samples[name].to_numpy()[keep]) + 1e-6, (name, error.max())
        for name in ("v_foot_x", "v_foot_z", "v_com_x", "L_cop_minus_L_com", "L_sum_signed"):
            error = np.abs(estimated[name] - true_features[name]).to_numpy()[keep]
            assert error.max() < 0.06 * np.ptp(true_features[name].to_numpy()[keep]) + 1e-6, (name, error.max())
        for name in FEATURES_MAIN:  # all of eq. (4): close on average
            error = np.abs(estimated[name] - true_features[name]).to_numpy()[keep]
            assert error.mean() < 0.01 * np.ptp(true_features[name].to_numpy()[keep]) + 1e-6, name
    assert checked > 2000


def test_base_velocity_is_the_contact_jacobian_solution(robot) -> None:
    """The estimated foot velocity makes the touching point's velocity zero, as Pinocchio's frame Jacobian says."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = np.zeros(len(Q_NAMES))
        q[2:] = rng.uniform(-0.4, 0.4, 4)
        v = np.zeros(len(Q_NAMES))
        v[2:] = rng.normal(size=4)
        for point, loads in (("heel", (300.0, 0.0)), ("toe", (0.0, 300.0))):
            # exact readings of a pivot about ``point``: a vertical load on it, rotated into the foot frame
            heel_force = to_foot_frame(0.0, loads[0], q[2])
            toe_force = to_foot_frame(0.0, loads[1], q[2])
            measurement = np.array([*q[3:], *v[3:], q[2:].sum(), v[2:].sum(), *heel_force, *toe_force])
            estimate = StreamingEstimator(robot).update(measurement)
            assert estimate[-1] == (ContactMode.HEEL if point == "heel" else ContactMode.TOE)
            assert np.allclose(estimate[2:6], q[2:]) and np.allclose(estimate[8:12], v[2:])
            v_est = estimate[6:12]
            pin.computeJointJacobians(robot.model, robot.data, estimate[:6])
            pin.updateFramePlacements(robot.model, robot.data)
            jacobian = pin.getFrameJacobian(robot.model, robot.data, robot.frame_ids[point],
                                            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            assert np.allclose(jacobian[[0, 2]] @ v_est, 0.0, atol=1e-12), point
            assert np.linalg.norm(v_est[:2]) > 1e-3  # a real rotation, so a real foot velocity
            position = pin.updateFramePlacement(robot.model, robot.data, robot.frame_ids[point]).translation
            assert position[2] == pytest.approx(0.0, abs=1e-12)  # the touching point on the ground


def test_hysteresis_switches_at_the_two_levels() -> None:
    force = np.array([0.0, 20.0, 12.0, 9.0, 7.0, 12.0, 14.0, 16.0, 9.0])
    assert contact_hysteresis(force, on=15.0, off=8.0).tolist() == [False, True, True, True, False, False, False,
                                                                   True, True]
    with pytest.raises(DatasetError, match="off < on"):
        contact_hysteresis(force, on=8.0, off=8.0)


def test_estimation_reads_only_the_measured_columns(make_cfg, robot) -> None:
    """Scrambling every true column changes nothing; a table without measured columns is a DatasetError."""
    _, samples = pushed(make_cfg, "abrupt", 550.0, SensorsConfig(kind="realistic"), t_final=3.5)
    reference = estimate_states(samples, robot)
    scrambled = samples.copy()
    truth = [c for c in samples.columns if c not in (*MEASURED_COLUMNS, "trajectory_id", "t")]
    scrambled[truth] = np.random.default_rng(0).normal(size=(len(samples), len(truth)))
    pd.testing.assert_frame_equal(estimate_states(scrambled, robot), reference)
    assert list(reference.columns) == ["trajectory_id", "t", *Q_NAMES, *(f"v_{n}" for n in Q_NAMES),
                                       "f_heel_x", "f_heel_z", "f_toe_x", "f_toe_z", "contact_mode"]
    with pytest.raises(DatasetError, match="meas_ankle"):
        estimate_states(samples.drop(columns=list(MEASURED_COLUMNS)), robot)


def test_realistic_experiment_runs_end_to_end_on_estimated_features(run_config, tmp_path, monkeypatch) -> None:
    """+experiment=abrupt sensors=realistic on a tiny data set: the features are computed from the estimate."""
    cfg = run_config("+experiment=abrupt", "dataset.n_per_fault=10", "dataset.chunk_size=10", "eval.n_folds=2",
                     "dataset.t_final=6.0",
                     "eval.tlt_step=0.5", "detectors=[threshold,ward]", "sensors=realistic")
    seen: list[pd.DataFrame] = []
    compute = compute_features

    def spy(samples, robot=None, **kwargs):
        seen.append(samples)
        return compute(samples, robot, **kwargs)

    monkeypatch.setattr("falldet.learn.chain.compute_features", spy)  # the run's chain computes them
    results = run_experiment(cfg, tmp_path / "run", "")
    assert set(results["detectors"]) == {"threshold", "ward"}
    assert results["n_trajectories"] == 10
    (features_input,) = seen
    assert not any(c.startswith("meas_") for c in features_input.columns)  # the estimate, not the raw table
    directory, trajectories, samples = pipeline.load_dataset(cfg, "")
    assert set(MEASURED_COLUMNS) <= set(samples.columns)
    pd.testing.assert_frame_equal(features_input, estimate_states(samples))
    assert not np.allclose(features_input["foot_angle"], samples["foot_angle"])  # measured, so not the truth
    # A data set without measured columns (as ideal sensors make) asked for realistic features: a clear error.
    ideal_tables = (directory, trajectories, samples.drop(columns=list(MEASURED_COLUMNS)))
    monkeypatch.setattr(pipeline, "load_dataset", lambda *_: ideal_tables)
    with pytest.raises(DatasetError, match="no measured columns"):
        start_run(cfg, tmp_path / "ideal", "")
    assert math.isfinite(results["oracle"]["mean_lead_time"])


class _Listener:
    """A streaming detector that never declares: the block's record then holds exactly the features it computed."""

    last_decision = 0.0

    def update(self, x: np.ndarray) -> bool:
        return False


def test_online_detector_block_computes_its_features_from_the_measurements(make_cfg, robot) -> None:
    """sensors=realistic: the block's features, sample for sample, are the offline features of the estimate."""
    names = FEATURES_MAIN
    block = FallDetector(SampleFeatures(names, robot), _Listener, robot.model.nq, period=0.03, t_start=2.0,
                         make_estimator=lambda: StreamingEstimator(robot))
    cfg = make_cfg(**{"fault.magnitude": 700.0, "fault.onset": 2.5, "prepush.magnitude": 100.0, "sim.t_final": 5.0})
    cfg.sensors = SensorsConfig(kind="realistic", seed=[5, 1, 2])
    trajectory = simulate(cfg, robot, detector=block)
    record = trajectory.simulator.contexts["detector"].discrete.table()
    samples = trajectory.samples.assign(trajectory_id=0)
    offline = compute_features(estimate_states(samples, robot), robot)
    offline = offline[offline["t"] >= 2.0 - 1e-9]
    assert len(record["t"]) == len(offline) > 50
    assert np.allclose(record["t"], offline["t"], rtol=0, atol=1e-12)
    assert np.allclose(record["features"], offline[list(names)].to_numpy(), rtol=1e-12, atol=1e-12)
    truth = compute_features(samples, robot)
    truth = truth[truth["t"] >= 2.0 - 1e-9]
    assert not np.allclose(record["features"], truth[list(names)].to_numpy(), rtol=1e-3, atol=1e-6)
    cfg.sensors.kind = "ideal"  # a measuring block needs the sensors
    with pytest.raises(ConfigError, match="sensors=realistic"):
        simulate(cfg, robot, detector=block)
