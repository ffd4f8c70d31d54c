"""The 1D CNN on raw signals: the hand-written backward pass against finite differences, determinism, learning,
safe saving, scikit-learn conformance, online = offline in the simulated loop, and the both run end to end."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from sklearn.linear_model import Ridge
from sklearn.utils.estimator_checks import check_param_validation, parametrize_with_checks

from falldet.data.store import read_dataset
from falldet.errors import ConfigError
from falldet.experiments.app.artifacts import load_model, save_model
from falldet.experiments.app.registry import check_detector_settings
from falldet.experiments.runs.animate import run_animate
from falldet.experiments.runs.online import chain_block
from falldet.experiments.runs.pipeline import run_experiment
from falldet.learn.chain import ChainInputs, FittedChain, first_sample_time
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import CNNDetector, CNNRegressor, OnlineDetector
from falldet.learn.detectors.convnet import init_params, layer_kernels, loss_and_gradient
from falldet.learn.evaluation import prepare_windows
from falldet.learn.labels import window_labels
from falldet.learn.metrics.outcomes import declaration_index, faulty_from_decision
from falldet.learn.signals import SignalSelector, raw_signals
from falldet.schema import LOG_TRUE_STATE_COLUMNS, MEASURED_COLUMNS
from falldet.sim.blocks.sensors import SensorsConfig
from falldet.sim.scenario import simulate

N_WINDOW = 10
ECFG = EvalConfig(n_folds=2)


# --------------------------------------------------------------------------- the network's gradient
def numeric_gradient(f, array: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central finite differences of the scalar ``f()`` with respect to every entry of ``array`` (changed in place)."""
    grad = np.zeros_like(array)
    for idx in np.ndindex(array.shape):
        old = array[idx]
        array[idx] = old + h
        up = f()
        array[idx] = old - h
        down = f()
        array[idx] = old
        grad[idx] = (up - down) / (2 * h)
    return grad


@pytest.mark.parametrize("loss", ["logistic", "squared"])
@pytest.mark.parametrize("n_window,n_conv,kernel", [(10, 2, 3), (6, 3, 2), (3, 2, 3)], ids=["paper", "deep", "short"])
def test_backward_pass_equals_finite_differences(loss, n_window, n_conv, kernel):
    """Every coefficient and intercept of every layer, weighted samples, the L2 term (kernels clipped in 'short')."""
    rng = np.random.default_rng(n_window + n_conv)
    x = rng.normal(size=(9, n_window, 4))
    y = np.where(rng.random(9) < 0.5, 1.0, -1.0) if loss == "logistic" else rng.normal(size=9)
    weight = rng.uniform(0.5, 2.0, size=9)
    params = init_params(rng, 4, layer_kernels(n_window, n_conv, kernel), 5, 6)
    for b in params[1]:
        b += rng.normal(scale=0.1, size=b.shape)  # no ReLU kink exactly at zero bias

    def value() -> float:
        return loss_and_gradient(params, x, y, weight, loss, 0.01)[0]

    _, (dcoefs, dints) = loss_and_gradient(params, x, y, weight, loss, 0.01)
    for arrays, grads in ((params[0], dcoefs), (params[1], dints)):
        for array, grad in zip(arrays, grads, strict=True):
            assert grad.shape == array.shape
            np.testing.assert_allclose(grad, numeric_gradient(value, array), rtol=1e-5, atol=1e-8)


def test_kernels_are_clipped_to_the_window():
    assert layer_kernels(10, 2, 3) == [3, 3]
    assert layer_kernels(3, 2, 3) == [3, 1]  # the second layer sees one sample
    assert layer_kernels(1, 2, 3) == [1, 1]


# --------------------------------------------------------------------------- fitting
def toy_windows(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Noise windows of 3 channels; faulty (-1) ones have channel 0 up by 3 to 6 sd over their last 4 samples."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, N_WINDOW, 3))
    y = np.where(rng.random(n) < 0.3, -1, 1)
    x[y == -1, -4:, 0] += np.linspace(3.0, 6.0, 4)
    return x.reshape(n, -1), y


def test_same_seed_same_weights_bit_for_bit():
    X, y = toy_windows(600, 0)
    a = CNNDetector(N_WINDOW, n_epochs=3, random_state=7).fit(X, y)
    b = CNNDetector(N_WINDOW, n_epochs=3, random_state=7).fit(X, y)
    c = CNNDetector(N_WINDOW, n_epochs=3, random_state=8).fit(X, y)
    for wa, wb, wc in zip(a.coefs_ + a.intercepts_, b.coefs_ + b.intercepts_, c.coefs_ + c.intercepts_, strict=True):
        assert np.array_equal(wa, wb)
        assert wa.shape == wc.shape
    assert a.loss_curve_ == b.loss_curve_
    assert not np.array_equal(a.coefs_[0], c.coefs_[0])  # the seed matters
    np.testing.assert_array_equal(a.decision_function(X), b.decision_function(X))


def test_learns_a_separable_problem_and_generalises():
    X, y = toy_windows(2000, 1)
    model = CNNDetector(N_WINDOW, random_state=0).fit(X, y)
    assert model.loss_curve_[-1] < 0.1 * model.loss_curve_[0]
    assert (model.predict(X) == y).mean() == 1.0
    X_test, y_test = toy_windows(1000, 2)
    assert (model.predict(X_test) == y_test).mean() >= 0.99
    assert list(model.classes_) == [-1, 1] and ((model.decision_function(X_test) > 0) == (y_test == 1)).mean() >= 0.99


def test_regressor_learns_a_nonlinear_time_structured_target():
    """Target: the mean absolute step of channel 1 along the window, which no linear model of the window gets."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=(3000, N_WINDOW, 3)).cumsum(axis=1) * 0.3
    target = np.abs(np.diff(x[:, :, 1], axis=1)).mean(axis=1)
    X = x.reshape(3000, -1)
    assert Ridge().fit(X[:2000], target[:2000]).score(X[2000:], target[2000:]) < 0.05
    model = CNNRegressor(N_WINDOW, n_epochs=40, batch_size=32, random_state=0).fit(X[:2000], target[:2000])
    assert model.score(X[2000:], target[2000:]) > 0.7


def test_save_and_load_round_trip_gives_equal_decisions(tmp_path):
    X, y = toy_windows(500, 4)
    model = CNNDetector(N_WINDOW, n_epochs=2, random_state=0).fit(X, y)
    regressor = CNNRegressor(N_WINDOW, n_epochs=2, random_state=0).fit(X, X[:, 0])
    loaded = load_model(save_model(model, tmp_path / "cnn.skops"))  # only trusted types, no pickle
    assert type(loaded) is CNNDetector and loaded.get_params() == model.get_params()
    np.testing.assert_array_equal(loaded.decision_function(X), model.decision_function(X))
    np.testing.assert_array_equal(load_model(save_model(regressor, tmp_path / "r.skops")).predict(X),
                                  regressor.predict(X))


def test_online_scorer_and_stream_equal_the_offline_decisions():
    X, y = toy_windows(300, 5)
    model = CNNDetector(N_WINDOW, n_epochs=2, random_state=0).fit(X, y)
    score = model.online_scorer()
    offline = model.decision_function(X[:50])
    np.testing.assert_allclose([score(row.reshape(N_WINDOW, 3)) for row in X[:50]], offline, rtol=1e-12, atol=1e-12)
    series = np.random.default_rng(0).normal(size=(40, 3))
    series[25:, 0] += np.arange(15) * 1.5  # a ramp: the stream should declare on it
    windows = np.lib.stride_tricks.sliding_window_view(series, (N_WINDOW, 3))[:, 0].reshape(-1, N_WINDOW * 3)
    stream = OnlineDetector(model, N_WINDOW, 3)
    declared = [stream.update(s) for s in series]
    index = declaration_index(faulty_from_decision(model.decision_function(windows)))
    assert index >= 0 and stream.declared_at == index + N_WINDOW - 1 and declared[-1]


# --------------------------------------------------------------------------- scikit-learn conformance
@parametrize_with_checks([CNNDetector(), CNNRegressor()])
def test_sklearn_compatible(estimator, check):
    check(estimator)


@pytest.mark.parametrize("estimator", [CNNDetector(), CNNRegressor()], ids=["detector", "regressor"])
def test_parameter_constraints_cover_every_parameter(estimator):
    check_param_validation(type(estimator).__name__, estimator)


def test_bad_cnn_settings_are_config_errors(run_config):
    cfg = run_config("+experiment=both", "cnn.n_filters=0")
    with pytest.raises(ConfigError, match="cnn.n_filters"):
        check_detector_settings("cnn", cfg)
    cfg = run_config("+experiment=both", "cnn.class_weight=even")
    with pytest.raises(ConfigError, match="cnn.class_weight"):
        check_detector_settings("cnn", cfg)


def test_signals_by_sensing():
    samples = pd.DataFrame(np.zeros((3, 2 + len(LOG_TRUE_STATE_COLUMNS))), columns=["trajectory_id", "t",
                                                                                    *LOG_TRUE_STATE_COLUMNS])
    assert list(raw_signals(samples, "ideal").columns) == ["trajectory_id", "t", *LOG_TRUE_STATE_COLUMNS]
    with pytest.raises(Exception, match="meas_ankle"):
        raw_signals(samples, "realistic")  # an ideal data set has no measurements
    row = np.arange(len(MEASURED_COLUMNS), dtype=float)
    assert list(SignalSelector(["meas_hip", "meas_ankle"], "realistic")(row)) == [2.0, 0.0]
    with pytest.raises(ConfigError, match="not among"):
        SignalSelector(["foot_x"], "realistic")


# --------------------------------------------------------------------------- online = offline, in the simulated loop
PUSHES = ((750.0, True), (250.0, False))  # (N, falls?) abrupt pushes at 2.5 s


def pushed(make_cfg, magnitude: float, sensing: str):
    cfg = make_cfg(**{"fault.type": "abrupt", "fault.magnitude": magnitude, "fault.onset": 2.5,
                      "prepush.magnitude": 100.0, "sim.t_final": 5.0})
    cfg.sensors = SensorsConfig(kind=sensing, seed=[3, int(magnitude), 2])
    return cfg


def outcomes(trajectories: list) -> pd.DataFrame:
    return pd.DataFrame({"trajectory_id": range(len(trajectories)), "fault_type": "abrupt", "onset": 2.5,
                         "fell": [t.fell for t in trajectories], "t_fall": [t.t_fall for t in trajectories]})


def signal_windows(trajectories: list, table: pd.DataFrame, sensing: str):
    samples = pd.concat([t.samples.assign(trajectory_id=i) for i, t in enumerate(trajectories)], ignore_index=True)
    signals = raw_signals(samples, sensing)
    return prepare_windows(signals, table, ECFG, feature_names=tuple(signals.columns[2:]), n_window=N_WINDOW)


@pytest.mark.parametrize("sensing", ["ideal", "realistic"])
def test_block_runs_the_cnn_as_offline(make_cfg, robot, sensing):
    """A CNN fitted on the raw-signal windows of two pushes (one falls) runs in the FallDetector block of a new
    simulation of each: the block's inputs, decision values and declaration equal the offline chain's on the
    logged samples of that same run (true states and forces, or with realistic sensing the measurements)."""
    first = [simulate(pushed(make_cfg, m, sensing), robot) for m, _ in PUSHES]
    table = outcomes(first)
    assert list(table["fell"]) == [fell for _, fell in PUSHES]
    windows = signal_windows(first, table, sensing)
    assert windows.feature_names == (LOG_TRUE_STATE_COLUMNS if sensing == "ideal" else MEASURED_COLUMNS)
    model = CNNDetector(N_WINDOW, n_epochs=30, batch_size=32, random_state=0).fit(
        windows.X, window_labels(windows, table, 0.6))
    for i, (magnitude, _) in enumerate(PUSHES):
        cfg = pushed(make_cfg, magnitude, sensing)
        chain = FittedChain(ChainInputs(windows.feature_names, robot, sensing=sensing, raw=True), model,
                            n_window=N_WINDOW, period=cfg.sim.record_period)
        block = chain_block(chain, t_start=first_sample_time(ECFG, "abrupt", 2.5))
        traj = simulate(cfg, robot, detector=block)
        record = traj.simulator.contexts["detector"].discrete
        online = record.table()
        offline = signal_windows([traj], outcomes([traj]), sensing)
        n = len(offline) + N_WINDOW - 1
        kept = np.r_[offline.X[0].reshape(N_WINDOW, -1), offline.X[1:, -len(offline.feature_names):]]
        np.testing.assert_array_equal(online["t"][N_WINDOW - 1: n], offline.t_end)
        np.testing.assert_array_equal(online["features"][:n], kept)
        decision = model.decision_function(offline.X)
        np.testing.assert_allclose(online["decision"][N_WINDOW - 1: n], decision, rtol=1e-10, atol=1e-10)
        idx = declaration_index(faulty_from_decision(decision))
        assert (idx >= 0) == PUSHES[i][1]  # the falling push is declared, the safe one is not
        if idx >= 0:
            assert record.t_declare == offline.t_end[idx] < traj.t_fall
        else:
            assert not online["declared"][:n].any()


def test_signal_chain_refuses_a_model_of_other_width(robot):
    X, y = toy_windows(200, 6)
    model = CNNDetector(N_WINDOW, n_epochs=1, random_state=0).fit(X, y)  # 3 channels
    with pytest.raises(ConfigError, match="fitted on 30 columns"):
        FittedChain(ChainInputs(LOG_TRUE_STATE_COLUMNS, robot, raw=True), model, n_window=N_WINDOW)


# --------------------------------------------------------------------------- the both run
def test_both_run_with_the_cnn_end_to_end(run_config, tmp_path):
    """+experiment=both detectors=[threshold,cnn] on a tiny data set: the CNN reads the raw signals, is searched,
    scored, saved and reloaded; the threshold baseline still reads its features, on the same windows' ends."""
    cfg = run_config("+experiment=both", "dataset.n_per_fault=12", "dataset.chunk_size=12", "dataset.t_final=6.0",
                     "eval.n_folds=2", "eval.val_fraction=0.4", "eval.tlt_step=0.5", "detectors=[threshold,cnn]",
                     "cnn.n_epochs=3")
    results = run_experiment(cfg, tmp_path / "run", "")
    cnn, threshold = results["detectors"]["cnn"], results["detectors"]["threshold"]
    assert cnn["config"]["features"] == list(LOG_TRUE_STATE_COLUMNS)
    assert threshold["config"]["features"] == list(cfg.features.names)
    assert results["cnn"]["n_epochs"] == 3 and len(cnn["folds"]) == 2
    assert all(0.0 <= f["fpr"] <= 1.0 and 0.0 <= f["fnr"] <= 1.0 for f in cnn["folds"])
    decisions = pd.read_parquet(tmp_path / "run" / "decisions.parquet")
    by = {name: d.sort_values(["fold", "trajectory_id", "t_end"]) for name, d in decisions.groupby("detector")}
    np.testing.assert_array_equal(by["cnn"]["t_end"], by["threshold"]["t_end"])  # same selection, same windows
    trajectories, samples = read_dataset(results["dataset"])
    trajectories = trajectories[trajectories["fault_type"].isin(["abrupt", "incipient"])]
    windows = prepare_windows(raw_signals(samples, "ideal"), trajectories, cfg.eval,
                              feature_names=LOG_TRUE_STATE_COLUMNS, n_window=N_WINDOW)
    for fold in (1, 2):
        path = tmp_path / "run" / "models" / f"cnn_fold{fold}.skops"
        if not path.exists():
            continue  # a fold whose TLT labels one class only has no model
        model = load_model(path)
        d = by["cnn"][by["cnn"]["fold"] == fold]
        test = windows.for_trajectories(d["trajectory_id"].unique())
        np.testing.assert_allclose(np.sort(model.decision_function(test.X)), np.sort(d["decision"]), rtol=1e-12)
    # +experiment=animate runs the saved CNN in the loop on a push (the run's own sensing), and refuses another.
    (tmp_path / "run" / ".hydra").mkdir()
    OmegaConf.save(OmegaConf.structured(cfg), tmp_path / "run" / ".hydra" / "config.yaml")
    fold = min(int(p.stem[-1]) for p in (tmp_path / "run" / "models").glob("cnn_fold*.skops"))
    show = ("+experiment=animate", f"animate.model={tmp_path / 'run'}", "animate.detector=cnn", f"animate.fold={fold}",
            "viz.html=false", "fault.type=abrupt", "fault.magnitude=750", "fault.onset=2.5", "sim.t_final=4.0")
    rec = run_animate(run_config(*show), tmp_path / "animate", "")
    assert np.isfinite(rec.decision[rec.t >= 2.0 + (N_WINDOW - 1) * 0.03 - 1e-9]).all()
    assert np.isnan(rec.decision[rec.t < 2.0]).all()
    with pytest.raises(ConfigError, match="trained on sensors=ideal"):
        run_animate(run_config(*show, "sensors=realistic"), tmp_path / "animate2", "")
