"""Detectors: scikit-learn conformance, the Ward effort against its definition, streaming vs offline."""

from __future__ import annotations

import dcor
import numpy as np
import pytest
from helpers.learning import FEATURES, make_dataset
from sklearn.utils.estimator_checks import check_param_validation, parametrize_with_checks

from falldet.learn.config import EvalConfig
from falldet.learn.detectors import OnlineDetector, SVMDetector, ThresholdDetector, WardEffortDetector
from falldet.learn.detectors.ward import distance_correlation_matrix, regularized_inverse
from falldet.learn.evaluation import prepare_windows
from falldet.learn.labels import window_labels
from falldet.learn.metrics.outcomes import declaration_index, faulty_from_decision


# --------------------------------------------------------------------------- scikit-learn conformance
# Default parameters. Ward's default n_window=None makes each column one sample of one feature, so the
# checks' arbitrary widths are valid windows; the experiments pass n_window=10.
@parametrize_with_checks([WardEffortDetector(), SVMDetector(), ThresholdDetector()])
def test_sklearn_compatible(estimator, check):
    check(estimator)


@pytest.mark.parametrize("estimator", [WardEffortDetector(), SVMDetector(), ThresholdDetector()],
                         ids=["ward", "svm", "threshold"])
def test_parameter_constraints_cover_every_parameter_and_fit_enforces_them(estimator):
    """scikit-learn's own check (not part of check_estimator): every parameter has a constraint, and fit
    raises InvalidParameterError on a value of a wrong type or out of range, for each parameter."""
    check_param_validation(type(estimator).__name__, estimator)


def test_ward_rejects_widths_that_are_not_whole_windows():
    X = np.random.default_rng(0).normal(size=(20, 7))
    y = np.r_[np.ones(10), -np.ones(10)]
    with pytest.raises(ValueError, match="not a whole number"):
        WardEffortDetector(n_window=3).fit(X, y)
    with pytest.raises(ValueError, match=r"'n_window' parameter of WardEffortDetector must be an int in the range \[2"):
        WardEffortDetector(n_window=1).fit(X, y)  # a window needs cluster A besides its last sample B
    with pytest.raises(ValueError, match="at least 2 samples"):
        WardEffortDetector(n_window=None).fit(X[:, :1], y)  # one column: a window of one sample


# --------------------------------------------------------------------------- Ward effort
def sse(points: np.ndarray, weight: np.ndarray) -> float:
    """Sum of squared errors about the cluster mean, weighted: sum_s (s - mu)^T W (s - mu)."""
    centred = points - points.mean(axis=0)
    return float(sum(c @ weight @ c for c in centred))


@pytest.mark.parametrize("n_window,d", [(10, 7), (4, 3), (2, 1)])
def test_ward_effort_equals_sse_difference(n_window, d):
    rng = np.random.default_rng(n_window * 10 + d)
    X = rng.normal(size=(60, n_window * d)) * rng.uniform(0.5, 3.0, n_window * d) + rng.normal(size=n_window * d)
    y = np.where(rng.random(60) < 0.7, 1, -1)
    det = WardEffortDetector(n_window=n_window).fit(X, y)
    weight = np.linalg.inv(det.correlation_) if d > 1 else np.ones((1, 1))
    # The definition, on the min-max scaled samples (per feature, fitted on all training samples).
    samples = X.reshape(-1, d)
    lo, hi = samples.min(axis=0), samples.max(axis=0)
    expected = []
    for row in X[:15]:
        s = (row.reshape(n_window, d) - lo) / (hi - lo)
        expected.append(sse(s, weight) - sse(s[:-1], weight) - 0.0)  # SSE_B = 0 for one point
    np.testing.assert_allclose(det.effort(X[:15]), expected, rtol=1e-9, atol=1e-12)


def test_ward_effort_unscaled_and_threshold():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(200, 5 * 2))
    y = np.where(np.arange(200) < 150, 1, -1)
    det = WardEffortDetector(n_window=5, scale=False).fit(X, y)
    weight = np.linalg.inv(det.correlation_)
    e0 = sse(X[0].reshape(5, 2), weight) - sse(X[0].reshape(5, 2)[:-1], weight)
    assert det.effort(X[:1])[0] == pytest.approx(e0, rel=1e-10)
    effort = det.effort(X)
    assert det.threshold_ == pytest.approx(effort[y == 1].max(), rel=1e-12)
    pred = det.predict(X)
    assert np.all(pred[y == 1] == 1)  # the threshold is the largest safe effort: no safe training window alarms
    assert np.array_equal(pred == -1, effort > det.threshold_)
    assert np.array_equal(det.decision_function(X) > 0, effort <= det.threshold_)


def test_ward_flags_a_jump_in_the_last_sample():
    rng = np.random.default_rng(4)
    base = rng.normal(scale=0.01, size=(100, 10, 3)) + rng.normal(size=(100, 1, 3))
    X = base.reshape(100, 30)
    y = np.ones(100, dtype=int)
    y[:2] = -1
    det = WardEffortDetector(n_window=10).fit(X, y)
    jump = base[5].copy()
    jump[-1] += 0.5
    assert det.predict(jump.reshape(1, 30))[0] == -1
    assert det.predict(base[5].reshape(1, 30))[0] == 1


def test_distance_correlation_matrix_matches_dcor():
    rng = np.random.default_rng(5)
    a = rng.normal(size=300)
    samples = np.c_[a, a**2 + 0.1 * rng.normal(size=300), rng.normal(size=300), np.full(300, 2.0)]
    r = distance_correlation_matrix(samples)
    assert np.allclose(r, r.T) and np.allclose(np.diag(r), 1.0)
    for i, j in [(0, 1), (0, 2), (1, 2)]:
        assert r[i, j] == pytest.approx(dcor.distance_correlation(samples[:, i], samples[:, j]), rel=1e-9)
    assert r[0, 1] > 0.4 > r[0, 2]  # a nonlinear dependence is seen; independence is near 0
    assert np.all(r[3, :3] == 0.0)  # a constant feature is uncorrelated


def test_regularized_inverse():
    spd = np.array([[1.0, 0.5], [0.5, 1.0]])
    np.testing.assert_allclose(regularized_inverse(spd, 1e-6), np.linalg.inv(spd), rtol=1e-12)
    indefinite = np.array([[1.0, 0.9, 0.9], [0.9, 1.0, 0.0], [0.9, 0.0, 1.0]])
    assert np.linalg.eigvalsh(indefinite).min() < 0
    inv = regularized_inverse(indefinite, 1e-3)
    assert np.linalg.eigvalsh(inv).min() > 0
    assert np.linalg.eigvalsh(inv).max() == pytest.approx(1e3)


def test_svm_sign_convention():
    rng = np.random.default_rng(6)
    X = np.r_[rng.normal(0.0, 0.3, size=(40, 4)), rng.normal(3.0, 0.3, size=(40, 4))]
    y = np.r_[np.ones(40), -np.ones(40)].astype(int)
    det = SVMDetector(C=10.0).fit(X, y)
    assert list(det.classes_) == [-1, 1]
    dec = det.decision_function(X)
    assert np.all(dec[:40] > 0) and np.all(dec[40:] < 0)
    assert np.array_equal(det.predict(X), y)


@pytest.mark.parametrize("gamma", ["scale", "auto", 0.7])
def test_svm_blocked_decision_equals_libsvm(gamma):
    """The BLAS path of decision_function gives libsvm's own values (several blocks, shifted features)."""
    rng = np.random.default_rng(7)
    X = rng.normal(size=(3000, 12)) * rng.uniform(0.1, 50.0, 12) + rng.uniform(-100.0, 100.0, 12)
    y = np.where(np.sin(X[:, 0] / 10.0) + 0.3 * rng.normal(size=3000) > 0, 1, -1)
    det = SVMDetector(C=10.0, gamma=gamma).fit(X[:2000], y[:2000])
    test = np.r_[X[2000:], X[2000:] * 1.5]  # also points outside the training range
    np.testing.assert_allclose(det.decision_function(test), det.pipeline_.decision_function(test), atol=1e-8)
    assert np.array_equal(det.decision_function(test) > 0, det.predict(test) == 1)


# --------------------------------------------------------------------------- online vs offline
@pytest.fixture(scope="module")
def trained():
    """SVM and Ward fitted on synthetic pendulum windows at TLT 0.3 s, plus held-out trajectories."""
    feats, traj = make_dataset(14, fault_types=("abrupt", "incipient"), seed=11)
    windows = prepare_windows(feats, traj, EvalConfig(), feature_names=FEATURES, n_window=10)
    train_ids = traj["trajectory_id"].to_numpy()[::2]
    train = windows.for_trajectories(train_ids)
    y = window_labels(train, traj, 0.3)
    detectors = {"svm": SVMDetector(C=10.0).fit(train.X, y), "ward": WardEffortDetector(n_window=10).fit(train.X, y)}
    test_ids = traj["trajectory_id"].to_numpy()[1::2]
    return detectors, windows, test_ids


@pytest.mark.parametrize("name", ["svm", "ward"])
@pytest.mark.parametrize("n_monitor", [1, 3])
def test_online_matches_offline(trained, name, n_monitor):
    detectors, windows, test_ids = trained
    det = detectors[name]
    online = OnlineDetector(det, n_window=10, n_features=len(FEATURES), n_monitor=n_monitor)
    n_declared = 0
    for tid in test_ids:
        w = windows.for_trajectories([tid])
        offline = det.decision_function(w.X)
        # The trajectory's samples: the first window, then the last sample of every later window.
        samples = np.r_[w.X[0].reshape(10, -1), w.X[1:, -len(FEATURES) :]]
        online.reset()
        values, flags = [], []
        for x in samples:
            flags.append(online.update(x))
            values.append(online.last_decision)
        assert np.all(np.isnan(values[:9])) and not any(flags[:9])
        np.testing.assert_allclose(values[9:], offline, rtol=1e-9, atol=1e-9)
        idx = declaration_index(faulty_from_decision(offline), n_monitor)
        if idx < 0:
            assert not online.declared
        else:
            n_declared += 1
            assert online.declared_at == idx + 9
            assert not any(flags[: idx + 9]) and all(flags[idx + 9 :])  # latched from the declaration on
    assert n_declared > 0  # the comparison covered declarations, not only quiet trajectories


def test_online_rejects_mismatched_shapes(trained):
    detectors, _, _ = trained
    with pytest.raises(ValueError, match="fitted on 40 columns"):
        OnlineDetector(detectors["svm"], n_window=5, n_features=len(FEATURES))


def collinear_windows(rng: np.random.Generator, n: int) -> np.ndarray:
    """Windows of two features x and 1 - x (as toe_minus_com_x and p_com_x with the foot still): R is singular."""
    x = np.cumsum(rng.normal(0.0, 0.01, size=(n, 10)), axis=1)
    return np.stack([x, 1.0 - x], axis=2).reshape(n, 20)


def test_a_singular_r_puts_the_effort_on_one_direction_unless_the_floor_is_relative():
    rng = np.random.default_rng(3)
    X = np.vstack([collinear_windows(rng, 200), collinear_windows(rng, 50) * 3.0])
    y = np.r_[np.ones(200), -np.ones(50)]
    absolute = WardEffortDetector(n_window=10, random_state=0).fit(X, y)
    np.testing.assert_allclose(absolute.correlation_, 1.0, atol=1e-9)  # distance correlation 1: singular R
    weights, shares = absolute.effort_shares(X)
    np.testing.assert_allclose(shares.sum(axis=1), 1.0)
    assert weights.max() / weights.min() > 1e5  # the 1e-6 floor: the null direction weighs a million times more
    assert np.median(shares[:, np.argmax(weights)]) > 0.999
    relative = WardEffortDetector(n_window=10, floor="relative", ridge=0.01, random_state=0).fit(X, y)
    weights, _ = relative.effort_shares(X)
    assert weights.max() / weights.min() == pytest.approx(100.0)  # condition number bounded by 1 / ridge
    # the effort is E = n_A/(n_A+1) d^T P d whatever the floor; check against the closed form
    w = X.reshape(-1, 10, 2)
    d = (w[:, -1] - w[:, :-1].mean(axis=1)) * relative.scale_
    np.testing.assert_allclose(relative.effort(X), 0.9 * np.einsum("ni,ij,nj->n", d, relative.precision_, d))
