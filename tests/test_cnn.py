"""The 1D CNN on raw signals: the hand-written backward pass against finite differences, determinism, learning,
safe saving, scikit-learn conformance, online = offline in the simulated loop, and the both run end to end."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.linear_model import Ridge
from sklearn.utils.estimator_checks import check_param_validation, parametrize_with_checks

from falldet.data.faults import DatasetConfig, FaultDraw
from falldet.data.generate import draw_scenario, generate_dataset
from falldet.data.store import read_dataset
from falldet.errors import ConfigError
from falldet.experiments.artifacts import load_model, save_model
from falldet.experiments.online import first_sample_time, signal_detector_block
from falldet.experiments.pipeline import run_experiment
from falldet.experiments.registry import validate_detector
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import CNNDetector, CNNRegressor, OnlineDetector
from falldet.learn.detectors.convnet import init_params, layer_kernels, loss_and_gradient
from falldet.learn.evaluation import prepare_windows
from falldet.learn.labels import window_labels
from falldet.learn.metrics import declaration_index, faulty_from_decision
from falldet.learn.signals import SignalSelector, raw_signals
from falldet.schema import LOG_TRUE_STATE_COLUMNS, MEASURED_COLUMNS, Q_NAMES
from falldet.sim.scenario import ScenarioConfig, simulate
from falldet.sim.sensors import SensorsConfig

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
    """Noise windows of 3 channels; faulty (-1) ones have channel 0 ramping up by 3 to 6 sd over their last 4 samples (separable)."""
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
        validate_detector("cnn", cfg)
    cfg = run_config("+experiment=both", "cnn.class_weight=even")
    with pytest.raises(ConfigError, match="cnn.class_weight"):
        validate_detector("cnn", cfg)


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
