"""The online FallDetector block in the diagram gives the offline path's features and declarations, sample for sample.

A small real data set (Pinocchio simulations, abrupt pushes), SVM and Ward fitted on
its windows at a fixed training lead time; then each trajectory is simulated again
with the detector block in the loop, and the block's per-sample features, decision
values and declaration sample are compared with the offline chain (compute_features ->
select_samples -> windows -> decision_function -> declaration_index) on the logger's
samples of the same run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from falldet.data.draws import draw_scenario
from falldet.data.faults import DatasetConfig, FaultDraw
from falldet.data.generate import generate_dataset
from falldet.data.store import read_dataset
from falldet.errors import ConfigError
from falldet.experiments.runs.online import chain_block, detector_block
from falldet.learn.chain import ChainInputs, FittedChain, first_sample_time
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import SVMDetector, WardEffortDetector
from falldet.learn.evaluation import prepare_windows
from falldet.learn.features import FEATURES_MAIN, compute_features
from falldet.learn.labels import window_labels
from falldet.learn.metrics.outcomes import declaration_index, faulty_from_decision
from falldet.schema import Q_NAMES
from falldet.sim.blocks.detector import FallDetector
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate

N_WINDOW = 10
ECFG = EvalConfig(n_folds=2)


@pytest.fixture(scope="module")
def small(tmp_path_factory, robot):
    """A 12-trajectory abrupt data set and the two detectors fitted on the windows of every second one at TLT 0.3 s.

    The comparison runs on the held-out half: on a training window the Ward effort can equal the
    threshold exactly, where rounding (1e-13) rather than the detector decides.
    """
    dataset = DatasetConfig(n_per_fault=12, fault_types=["abrupt"], t_final=6.0, chunk_size=12,
                            root=str(tmp_path_factory.mktemp("datasets")))
    scenario = ScenarioConfig()
    trajectories, samples = read_dataset(generate_dataset(scenario, dataset, progress=False))
    windows = prepare_windows(compute_features(samples, robot), trajectories, ECFG, feature_names=FEATURES_MAIN,
                              n_window=N_WINDOW)
    train = windows.for_trajectories(trajectories["trajectory_id"].to_numpy()[::2])
    y = window_labels(train, trajectories, 0.3)
    models = {"svm": SVMDetector(C=10.0).fit(train.X, y),
              "ward": WardEffortDetector(n_window=N_WINDOW).fit(train.X, y)}
    return scenario, dataset, trajectories.iloc[1::2], samples, models


def rerun(small, row, name, robot):
    """One data set trajectory simulated again with the block; returns (trajectory, block record)."""
    scenario, dataset, *_, models = small
    draw = FaultDraw(int(row.trajectory_id), row.fault_type, row.magnitude, row.onset, row.duration,
                     row.prepush_magnitude)
    cfg = draw_scenario(scenario, dataset, draw)
    chain = FittedChain(ChainInputs(FEATURES_MAIN, robot), models[name], n_window=N_WINDOW,
                        period=cfg.sim.record_period)
    block = chain_block(chain, t_start=first_sample_time(ECFG, row.fault_type, row.onset))
    traj = simulate(cfg, robot, detector=block)
    return traj, traj.simulator.contexts["detector"].discrete


@pytest.mark.parametrize("name", ["svm", "ward"])
def test_block_matches_offline_sample_for_sample(small, name, robot):
    _, _, trajectories, samples, models = small
    model = models[name]
    assert 0 < trajectories["fell"].sum() < len(trajectories)  # both outcomes are covered
    n_declared = 0
    for row in trajectories.itertuples():
        traj, record = rerun(small, row, name, robot)
        # The re-simulation reproduces the data set's trajectory (what +experiment=animate relies on).
        stored = samples[samples.trajectory_id == row.trajectory_id]
        np.testing.assert_array_equal(traj.samples[list(Q_NAMES)].to_numpy(), stored[list(Q_NAMES)].to_numpy())
        assert traj.fell == row.fell

        offline = traj.samples.assign(trajectory_id=row.trajectory_id)
        windows = prepare_windows(compute_features(offline, robot), trajectories, ECFG, feature_names=FEATURES_MAIN,
                                  n_window=N_WINDOW)
        online = record.table()
        # The block saw exactly the offline selection's samples, from its first on (a safe trajectory's
        # offline selection stops at t_transient + safe_duration; the block goes on to t_final).
        n = len(windows) + N_WINDOW - 1
        first = windows.X[0].reshape(N_WINDOW, -1)
        kept = np.r_[first, windows.X[1:, -len(FEATURES_MAIN):]]
        assert online["t"][0] == windows.t_start[0]
        np.testing.assert_array_equal(online["t"][N_WINDOW - 1: n], windows.t_end)
        np.testing.assert_allclose(online["features"][:n], kept, rtol=1e-12, atol=1e-12)
        decision = model.decision_function(windows.X)
        assert np.isnan(online["decision"][: N_WINDOW - 1]).all()
        np.testing.assert_allclose(online["decision"][N_WINDOW - 1: n], decision, rtol=1e-9, atol=1e-9)
        idx = declaration_index(faulty_from_decision(decision))
        declared_offline = online["declared"][:n]
        if idx < 0:
            assert not declared_offline.any()
        else:
            n_declared += 1
            assert record.t_declare == windows.t_end[idx]
            assert not declared_offline[: idx + N_WINDOW - 1].any() and declared_offline[idx + N_WINDOW - 1:].all()
    assert n_declared > 0  # declarations were compared, not only quiet trajectories


def test_block_outputs_and_bad_model(small, robot):
    *_, models = small
    block = detector_block(models["ward"], FEATURES_MAIN, N_WINDOW, robot=robot, period=0.03, t_start=0.0)
    ctx = block.create_context()
    assert math.isnan(ctx.eval_output("decision")[0]) and ctx.eval_output("declared")[0] == 0.0
    with pytest.raises(ConfigError, match="fitted on 70 columns"):
        detector_block(models["svm"], FEATURES_MAIN[:3], N_WINDOW, robot=robot, period=0.03, t_start=0.0)
    with pytest.raises(ConfigError, match="needs measured=True"):
        FallDetector(lambda *_: np.zeros(1), lambda: None, robot.model.nq, make_estimator=lambda: None, measured=False)


def test_block_time_to_fall_matches_the_regressor_offline(small, robot):
    """The block's time_to_fall, sample for sample, is the regressor's offline prediction of the same windows once
    the detector has declared, and NaN before (the countdown belongs to a declaration: no number over a robot that
    is not falling, however confident the regressor learnt on falls alone)."""
    from falldet.learn.ttf import TimeToFallRegressor, time_to_fall, training_rows

    scenario, dataset, held_out, samples, models = small
    trajectories, _ = read_dataset(generate_dataset(scenario, dataset, progress=False))  # cached: all of them
    windows = prepare_windows(compute_features(samples, robot), trajectories, ECFG, feature_names=FEATURES_MAIN,
                              n_window=N_WINDOW)
    train = training_rows(windows, trajectories, trajectories["trajectory_id"].to_numpy()[::2])
    regressor = TimeToFallRegressor(max_iter=80).fit(windows.X[train], time_to_fall(windows, trajectories)[train])
    n_declared = n_hidden = 0
    for row in held_out.itertuples():
        draw = FaultDraw(int(row.trajectory_id), row.fault_type, row.magnitude, row.onset, row.duration,
                         row.prepush_magnitude)
        cfg = draw_scenario(scenario, dataset, draw)
        block = detector_block(models["svm"], FEATURES_MAIN, N_WINDOW, robot=robot, period=cfg.sim.record_period,
                               t_start=first_sample_time(ECFG, row.fault_type, row.onset), ttf=regressor)
        traj = simulate(cfg, robot, detector=block)
        record = traj.simulator.contexts["detector"].discrete.table()
        offline = prepare_windows(compute_features(traj.samples.assign(trajectory_id=row.trajectory_id), robot),
                                  trajectories, ECFG, feature_names=FEATURES_MAIN, n_window=N_WINDOW)
        n = len(offline) + N_WINDOW - 1
        predicted = np.full(n, np.nan)
        predicted[N_WINDOW - 1:] = regressor.predict(offline.X)
        declared = record["declared"][:n]
        np.testing.assert_allclose(record["ttf"][:n], np.where(declared, predicted, np.nan), rtol=0, atol=1e-12)
        assert np.isnan(record["ttf"][~record["declared"]]).all()
        ctx = traj.simulator.contexts["detector"]
        np.testing.assert_equal(ctx.eval_output("time_to_fall")[0], record["ttf"][-1])
        n_declared += int(declared[N_WINDOW - 1:].sum())
        n_hidden += int(np.isfinite(predicted[~declared]).sum())
    assert n_declared > 20 and n_hidden > 100  # both: countdowns shown, and a regressor's numbers held back
    narrow = TimeToFallRegressor(max_iter=2).fit(windows.X[train][:, :7], time_to_fall(windows, trajectories)[train])
    with pytest.raises(ConfigError, match="time-to-fall regressor was fitted on 7 columns"):
        detector_block(models["svm"], FEATURES_MAIN, N_WINDOW, robot=robot, period=0.03, t_start=0.0, ttf=narrow)
