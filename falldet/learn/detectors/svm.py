"""SVM fall detector (Section III.A): min-max scaling + soft-margin RBF SVC on flattened windows.

``decision_function > 0`` is ``classes_[1]`` (safe, +1), ``< 0`` faulty (-1), as the paper.
No ``probability=True`` (its internal Platt scaling is deprecated in scikit-learn 1.9 and
the detector only needs the sign of the decision value).
"""

from __future__ import annotations

from collections.abc import Callable
from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import MinMaxScaler
from sklearn.svm import SVC
from sklearn.utils.validation import check_is_fitted, validate_data

from falldet.learn.sklearn_compat import Interval, StrOptions, fit_context, svc_gamma


class SVMDetector(ClassifierMixin, BaseEstimator):
    """``Pipeline(MinMaxScaler, SVC(kernel="rbf"))`` as one estimator; the fitted pipeline is ``pipeline_``.

    Parameters mirror SVC's: ``C`` (soft margin), ``gamma`` (RBF width, "scale", "auto"
    or a float), ``class_weight``, ``tol``, ``cache_size`` (MB), ``max_iter``.
    """

    # SVC's own constraints, except that gamma must be > 0 (gamma = 0 makes every kernel value 1:
    # a constant decision). Validated once in fit, so the inner SVC skips its own validation.
    _parameter_constraints: dict = {
        "C": [Interval(Real, 0.0, None, closed="neither")],
        "gamma": [StrOptions({"scale", "auto"}), Interval(Real, 0.0, None, closed="neither")],
        "class_weight": [StrOptions({"balanced"}), dict, None],
        "tol": [Interval(Real, 0.0, None, closed="neither")],
        "cache_size": [Interval(Real, 0.0, None, closed="neither")],
        "max_iter": [Interval(Integral, -1, None, closed="left")],
    }

    def __init__(
        self,
        C: float = 1.0,
        gamma: float | str = "scale",
        *,
        class_weight: dict | str | None = None,
        tol: float = 1e-3,
        cache_size: float = 500.0,
        max_iter: int = -1,
    ) -> None:
        self.C = C
        self.gamma = gamma
        self.class_weight = class_weight
        self.tol = tol
        self.cache_size = cache_size
        self.max_iter = max_iter

    @fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y) -> SVMDetector:
        """Fit the scaler and the SVC on training windows (parameters validated first)."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        svc = SVC(
            kernel="rbf",
            C=self.C,
            gamma=self.gamma,
            class_weight=self.class_weight,
            tol=self.tol,
            cache_size=self.cache_size,
            max_iter=self.max_iter,
        )
        self.pipeline_ = Pipeline([("scale", MinMaxScaler()), ("svc", svc)]).fit(X, y)
        self.classes_ = self.pipeline_.classes_
        self.n_iter_ = svc.n_iter_
        return self

    def decision_function(self, X) -> np.ndarray:
        """Signed distance to the margin: > 0 safe (classes_[1]), < 0 faulty.

        Binary problems are scored in blocks with BLAS (``|s - x|^2`` expanded, one matrix
        product per block): about twice libsvm's speed on the TLT search's large
        validation sets, and the same value to ~1e-10 (see the tests).
        """
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        if len(self.classes_) != 2:
            return self.pipeline_.decision_function(X)
        scaler: MinMaxScaler = self.pipeline_.named_steps["scale"]
        svc: SVC = self.pipeline_.named_steps["svc"]
        sv = svc.support_vectors_
        sv_sq = np.einsum("ij,ij->i", sv, sv)
        coef, intercept, gamma = svc.dual_coef_[0], float(svc.intercept_[0]), svc_gamma(svc)
        out = np.empty(X.shape[0])
        block = max(1, min(4096, (1 << 24) // max(1, sv.shape[0])))  # <= 128 MB of kernel values per block
        for start in range(0, X.shape[0], block):
            z = X[start : start + block] * scaler.scale_ + scaler.min_
            dist = (sv_sq[None, :] - 2.0 * (z @ sv.T)) + np.einsum("ij,ij->i", z, z)[:, None]
            np.maximum(dist, 0.0, out=dist)
            np.multiply(dist, -gamma, out=dist)
            out[start : start + block] = np.exp(dist, out=dist) @ coef + intercept
        return out

    def predict(self, X) -> np.ndarray:
        """Class labels."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return self.pipeline_.predict(X)

    def online_scorer(self) -> Callable[[np.ndarray], float]:
        """A lean ``window (n_window, d) -> decision value`` for streaming (binary problems).

        Evaluates ``sum_i dual_coef_i exp(-gamma |sv_i - s(x)|^2) + intercept`` with numpy,
        skipping scikit-learn's per-call validation; same value as :meth:`decision_function`.
        """
        check_is_fitted(self)
        if len(self.classes_) != 2:
            raise ValueError("online_scorer supports binary detectors only")
        scaler: MinMaxScaler = self.pipeline_.named_steps["scale"]
        svc: SVC = self.pipeline_.named_steps["svc"]
        sv = np.ascontiguousarray(svc.support_vectors_)
        sv_sq = np.einsum("ij,ij->i", sv, sv)
        coef = np.ascontiguousarray(svc.dual_coef_[0])
        intercept = float(svc.intercept_[0])
        gamma = svc_gamma(svc)
        mul, add = scaler.scale_.copy(), scaler.min_.copy()

        def score(window: np.ndarray) -> float:
            x = window.reshape(-1) * mul + add
            dist = sv_sq - 2.0 * (sv @ x) + x @ x
            return float(coef @ np.exp(-gamma * dist)) + intercept

        return score
