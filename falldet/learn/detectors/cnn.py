"""1D CNN fall detector and time-to-fall regressor on windows of raw signals (the Digit line, arXiv 2309.14546).

Both estimators read flattened windows like every falldet detector (``n_window`` samples of
``n_features_in_ / n_window`` channels, oldest first), standardise each channel with the
mean and standard deviation of the training samples, and run the numpy network of
:mod:`falldet.learn.detectors.convnet` (conv1d + ReLU layers, global average pooling, a dense
ReLU layer, one output), trained by minibatch Adam from a seeded initialisation.

- :class:`CNNDetector` (classifier): logistic loss on ``+1`` = ``classes_[1]`` (safe) and
  ``-1`` = ``classes_[0]`` (faulty); ``decision_function`` is the logit, > 0 safe, the sign
  convention of every falldet detector.
- :class:`CNNRegressor`: the same network with the squared loss on a standardised target,
  e.g. the time to fall ``t_fall - t`` (:func:`time_to_fall_target`).

The fitted state is numpy arrays and numbers only, so skops saves and loads it without pickle.
"""

from __future__ import annotations

from collections.abc import Callable
from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin, RegressorMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted, validate_data

from falldet.learn.detectors.convnet import forward, init_params, layer_kernels, train
from falldet.learn.detectors.windowed import safe_faulty_target
from falldet.learn.sklearn_compat import Interval, StrOptions, fit_context
from falldet.learn.windows import Windows

#: Windows scored per forward pass (bounds the memory of the conv patches).
SCORE_BLOCK = 8192
#: Batches per epoch at least (``batch_size`` shrinks on small training sets, which would otherwise get few steps).
MIN_BATCHES = 10

_CONSTRAINTS: dict = {
    "n_window": [Interval(Integral, 1, None, closed="left"), None],
    "n_conv": [Interval(Integral, 1, None, closed="left")],
    "n_filters": [Interval(Integral, 1, None, closed="left")],
    "kernel_size": [Interval(Integral, 1, None, closed="left")],
    "hidden": [Interval(Integral, 1, None, closed="left")],
    "n_epochs": [Interval(Integral, 1, None, closed="left")],
    "batch_size": [Interval(Integral, 1, None, closed="left")],
    "learning_rate": [Interval(Real, 0.0, None, closed="neither")],
    "alpha": [Interval(Real, 0.0, None, closed="left")],
    "backend": [StrOptions({"jax", "numpy"})],
    "random_state": ["random_state"],
}


class _WindowCNN(BaseEstimator):
    """What the classifier and the regressor share: parameters, window shape, scaling, the network and its fit."""

    _parameter_constraints: dict = dict(_CONSTRAINTS)
    _loss = "logistic"

    def __init__(self, n_window: int | None = None, *, n_conv: int = 2, n_filters: int = 16, kernel_size: int = 3,
                 hidden: int = 16, n_epochs: int = 20, batch_size: int = 512, learning_rate: float = 3e-3,
                 alpha: float = 1e-4, backend: str = "numpy", random_state: int | None = None) -> None:
        self.n_window = n_window
        self.backend = backend
        self.n_conv = n_conv
        self.n_filters = n_filters
        self.kernel_size = kernel_size
        self.hidden = hidden
        self.n_epochs = n_epochs
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.alpha = alpha
        self.random_state = random_state

    def _window_shape(self, n_columns: int) -> tuple[int, int]:
        """``(samples per window, channels)``; ``n_window=None``: the row is one window of one channel."""
        m = n_columns if self.n_window is None else self.n_window
        if n_columns % m:
            raise ValueError(f"n_features = {n_columns} columns are not a whole number of n_window={m} samples")
        return m, n_columns // m

    def _scaled(self, X: np.ndarray) -> np.ndarray:
        """(n, n_window, channels) windows, standardised per channel with the training statistics."""
        return (X.reshape(X.shape[0], self.n_window_, self.n_channels_) - self.mean_) / self.scale_

    def _fit_network(self, X: np.ndarray, target: np.ndarray, weight: np.ndarray) -> None:
        """Scaling statistics, seeded initialisation and Adam training of the network (fitted attributes set)."""
        self.n_window_, self.n_channels_ = self._window_shape(X.shape[1])
        samples = X.reshape(-1, self.n_channels_)
        self.mean_ = samples.mean(axis=0)
        std = samples.std(axis=0)
        self.scale_ = np.where(std > 0, std, 1.0)
        rng = np.random.default_rng(check_random_state(self.random_state).randint(2**31))
        self.kernels_ = layer_kernels(self.n_window_, self.n_conv, self.kernel_size)
        self.coefs_, self.intercepts_ = init_params(rng, self.n_channels_, self.kernels_, self.n_filters, self.hidden)
        self.batch_size_ = min(self.batch_size, -(-X.shape[0] // MIN_BATCHES))
        trainer = train
        if self.backend == "jax":
            from falldet.learn.detectors.convnet_jax import train_jax as trainer
        self.loss_curve_ = trainer((self.coefs_, self.intercepts_), self._scaled(X), target, weight, loss=self._loss,
                                   alpha=self.alpha, n_epochs=self.n_epochs, batch_size=self.batch_size_,
                                   learning_rate=self.learning_rate, rng=rng)
        self.n_iter_ = self.n_epochs

    def _output(self, X) -> np.ndarray:
        """The network's output on flattened windows (validated)."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        params = (self.coefs_, self.intercepts_)
        out = np.empty(X.shape[0])
        for start in range(0, X.shape[0], SCORE_BLOCK):  # blocks: the conv patches of 100k windows would be GBs
            out[start : start + SCORE_BLOCK] = forward(params, self._scaled(X[start : start + SCORE_BLOCK]))[0]
        return out

    def online_scorer(self) -> Callable[[np.ndarray], float]:
        """A lean ``window (n_window, channels) -> output`` for streaming (no validation), as :meth:`_output`."""
        check_is_fitted(self)
        params, mean, scale = (self.coefs_, self.intercepts_), self.mean_, self.scale_
        post = self._post_output()

        def score(window: np.ndarray) -> float:
            return post(float(forward(params, ((window - mean) / scale)[None])[0][0]))

        return score

    def _post_output(self) -> Callable[[float], float]:
        return float


class CNNDetector(ClassifierMixin, _WindowCNN):
    """1D CNN fall detector; labels ``classes_[1]`` safe (+1), ``classes_[0]`` faulty (-1).

    Parameters
    ----------
    n_window : int or None, default=None
        Samples per window; None treats the whole row as one window of a single channel
        (the experiments pass ``features.n_window``, 10).
    n_conv, n_filters, kernel_size : int, default=2, 16, 3
        Conv layers, filters per layer, kernel length (shortened where a window is too short).
    hidden : int, default=16
        Units of the dense layer after the global average pooling.
    n_epochs, batch_size, learning_rate, alpha : default=20, 512, 3e-3, 1e-4
        Adam's epochs, minibatch size (at most: an epoch has at least :data:`MIN_BATCHES` batches,
        ``batch_size_``) and step; the L2 penalty on the weights.
    backend : {"numpy", "jax"}, default="numpy"
        What trains the network: the numpy backward pass and Adam, or JAX's autodiff and optax's Adam
        (:mod:`falldet.learn.detectors.convnet_jax`); either way the fitted model scores in numpy.
    class_weight : {"balanced"}, dict or None, default=None
        Weigh each class inversely to its frequency in the training windows, or by ``{label: weight}``.
    random_state : int, RandomState or None
        Seed of the initial weights and of the minibatch shuffles.
    """

    _parameter_constraints: dict = _CONSTRAINTS | {"class_weight": [StrOptions({"balanced"}), dict, None]}

    def __init__(self, n_window: int | None = None, *, n_conv: int = 2, n_filters: int = 16, kernel_size: int = 3,
                 hidden: int = 16, n_epochs: int = 20, batch_size: int = 512, learning_rate: float = 3e-3,
                 alpha: float = 1e-4, class_weight: str | None = None, backend: str = "numpy",
                 random_state: int | None = None) -> None:
        super().__init__(n_window, n_conv=n_conv, n_filters=n_filters, kernel_size=kernel_size, hidden=hidden,
                         n_epochs=n_epochs, batch_size=batch_size, learning_rate=learning_rate, alpha=alpha,
                         backend=backend, random_state=random_state)
        self.class_weight = class_weight

    @fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y) -> CNNDetector:
        """Standardise, then train the network on the logistic loss (parameters validated first)."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        self.classes_, safe = safe_faulty_target(y, "CNNDetector")
        target = np.where(safe, 1.0, -1.0)
        weight = np.ones(len(y))
        if self.class_weight == "balanced":
            n_safe = safe.sum()
            weight = np.where(safe, len(y) / (2.0 * n_safe), len(y) / (2.0 * (len(y) - n_safe)))
        elif isinstance(self.class_weight, dict):
            faulty_w, safe_w = (float(self.class_weight.get(c, 1.0)) for c in self.classes_)
            weight = np.where(safe, safe_w, faulty_w)
        self._fit_network(X, target, weight)
        return self

    def decision_function(self, X) -> np.ndarray:
        """The logit of safe: > 0 safe (``classes_[1]``), <= 0 faulty."""
        return self._output(X)

    def predict(self, X) -> np.ndarray:
        """``classes_[1]`` (safe) where the decision is positive, else ``classes_[0]``."""
        check_is_fitted(self)
        return self.classes_[(self.decision_function(X) > 0).astype(int)]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False  # binary safe/faulty: a multi-class y is refused with a clear error
        return tags


class CNNRegressor(RegressorMixin, _WindowCNN):
    """The same network with the squared loss: predicts a real target of a window (e.g. the time to fall, s).

    The target is standardised with its training mean and standard deviation; the
    parameters are :class:`CNNDetector`'s, without ``class_weight``.
    """

    _loss = "squared"

    @fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y) -> CNNRegressor:
        """Standardise inputs and target, then train the network on the squared loss."""
        X, y = validate_data(self, X, y, dtype=np.float64, y_numeric=True)
        self.y_mean_ = float(y.mean())
        std = float(y.std())
        self.y_scale_ = std if std > 0 else 1.0
        self._fit_network(X, (y - self.y_mean_) / self.y_scale_, np.ones(len(y)))
        return self

    def predict(self, X) -> np.ndarray:
        """The predicted target of each window."""
        return self._output(X) * self.y_scale_ + self.y_mean_

    def _post_output(self) -> Callable[[float], float]:
        mean, scale = self.y_mean_, self.y_scale_
        return lambda z: z * scale + mean

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        # With n_window=None a row is a window of one channel, and global pooling over it is blind to which
        # column holds what: the checks' tabular regression (one informative column) is not a time series.
        tags.regressor_tags.poor_score = True
        return tags


def time_to_fall_target(windows: Windows, trajectories: pd.DataFrame, *, clip: float) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, target)``: the windows of falling trajectories that end at or after the fault's onset, and their
    time to fall ``t_fall - t_end`` clipped at ``clip`` s (beyond it the fall is taken as not yet decided)."""
    info = trajectories.set_index("trajectory_id")
    fell = info["fell"].astype(bool).reindex(windows.trajectory_id).to_numpy(dtype=bool, na_value=False)
    t_fall = info["t_fall"].astype(float).reindex(windows.trajectory_id).to_numpy()
    onset = info["onset"].astype(float).reindex(windows.trajectory_id).to_numpy()
    rows = np.flatnonzero(fell & (windows.t_end >= onset) & (windows.t_end < t_fall))
    return rows, np.minimum(t_fall[rows] - windows.t_end[rows], clip)


__all__ = ["MIN_BATCHES", "SCORE_BLOCK", "CNNDetector", "CNNRegressor", "time_to_fall_target"]
