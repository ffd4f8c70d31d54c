"""Ward minimum-variance nearest-neighbour fall detector (Section III.B, eq. (5)-(6)).

For a flattened window, cluster A is its first ``n_window - 1`` samples and B its last
sample. The effort to merge them is ``E_AB = SSE(A u B) - SSE(A)`` (``SSE(B) = 0``), with
``SSE(S) = sum_{s in S} (s - mu_S)^T R^-1 (s - mu_S)`` and R the distance-correlation
matrix of the features on safe training data. With one point in B this has the closed
form ``E_AB = n_A / (n_A + 1) (b - mu_A)^T R^-1 (b - mu_A)``, used here.

A window is faulty when E exceeds ``threshold_``, the largest effort over the safe
training windows. ``decision_function`` returns ``threshold_ - E`` so that, as for the
SVM, positive means safe (``classes_[1]``) and negative or zero means faulty; the
effort itself is :meth:`WardEffortDetector.effort`. (Ties E == threshold_ count as safe:
the safe training window that set the threshold is not a false alarm. The decision
adds one float ulp to the threshold so that ``decision > 0`` is exactly ``E <= threshold_``.)
"""

from __future__ import annotations

from collections.abc import Callable
from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted, check_random_state, validate_data

from falldet.learn.detectors.windowed import safe_faulty_target, window_shape
from falldet.learn.sklearn_compat import Interval, StrOptions, fit_context


def distance_correlation_matrix(samples: np.ndarray) -> np.ndarray:
    """Symmetric matrix of pairwise distance correlations of the columns (1 on the diagonal).

    Uses dcor's O(n log n) ``method="avl"`` for each 1-D pair. A constant column is
    uncorrelated with everything (0 off the diagonal).
    """
    import dcor  # lazily: its numba kernels take seconds to import

    samples = np.asarray(samples, dtype=float)
    d = samples.shape[1]
    r = np.eye(d)
    varying = np.ptp(samples, axis=0) > 0 if samples.shape[0] else np.zeros(d, dtype=bool)
    for i in range(d):
        for j in range(i + 1, d):
            if varying[i] and varying[j] and samples.shape[0] > 1:
                r[i, j] = r[j, i] = dcor.distance_correlation(samples[:, i], samples[:, j], method="avl")
    return r


def regularized_inverse(r: np.ndarray, ridge: float, *, relative: bool = False) -> np.ndarray:
    """Inverse of a symmetric matrix with its eigenvalues floored at ``ridge`` (times the largest, if ``relative``).

    A distance-correlation matrix is symmetric with a unit diagonal but need not be
    positive definite; flooring the spectrum keeps the weighted distance a metric. An
    absolute floor (the paper-like default, 1e-6) lets a near-null direction of R weigh
    up to 1e6 times the others; a relative floor bounds R's condition number by ``1 / ridge``.
    """
    eigval, eigvec = np.linalg.eigh(0.5 * (r + r.T))
    floor = ridge * eigval.max() if relative else ridge
    eigval = np.maximum(eigval, floor)
    return (eigvec / eigval) @ eigvec.T


class WardEffortDetector(ClassifierMixin, BaseEstimator):
    """Ward-effort detector on flattened windows; labels: ``classes_[1]`` safe (+1), ``classes_[0]`` faulty (-1).

    Parameters
    ----------
    n_window : int or None, default=None
        Samples per window; each row of X is ``n_window`` samples of
        ``n_features_in_ / n_window`` features, oldest first. ``None``, the default,
        treats every column as one sample of a single feature (a univariate window of
        ``n_features_in_`` samples), so any X of at least 2 columns is valid; the
        experiments pass the window length of their windows (``features.n_window``,
        10). A width that is not a multiple raises ValueError.
    scale : bool, default=True
        Min-max scale each feature to [0, 1] on the training windows (the paper scales
        all data). Scaling is per feature, shared by all positions in the window, so
        that B and A stay comparable.
    ridge : float, default=1e-6
        Eigenvalue floor of R before inversion (see ``floor``).
    floor : {"absolute", "relative"}, default="absolute"
        ``"absolute"``: R's eigenvalues are floored at ``ridge`` (the default, closest to
        the paper's plain inverse). ``"relative"``: at ``ridge`` times R's largest
        eigenvalue, bounding its condition number. On the eq. (4) features R is singular
        (``toe_minus_com_x`` and ``p_com_x``, ``L_cop_minus_L_com`` and ``v_com_x`` have
        distance correlation 1 on safe data, a foot that does not move), so with the
        absolute floor one null direction carries nearly all of the effort
        (:meth:`effort_shares`); ``floor="relative", ridge=0.01`` weighs it at most 100
        times the strongest direction.
    max_dcor_samples : int or None, default=None
        Compute R on at most this many randomly chosen safe samples (speed); None = all.
    random_state : int, Generator-compatible seed or None
        Seed for that subsample.
    """

    _parameter_constraints: dict = {
        "n_window": [Interval(Integral, 2, None, closed="left"), None],  # cluster A needs a sample besides B
        "scale": ["boolean"],
        "ridge": [Interval(Real, 0.0, None, closed="neither")],  # a floor of 0 would allow a singular R
        "floor": [StrOptions({"absolute", "relative"})],
        "max_dcor_samples": [Interval(Integral, 2, None, closed="left"), None],  # dcor needs 2 samples
        "random_state": ["random_state"],
    }

    def __init__(
        self,
        n_window: int | None = None,
        *,
        scale: bool = True,
        ridge: float = 1e-6,
        floor: str = "absolute",
        max_dcor_samples: int | None = None,
        random_state: int | None = None,
    ) -> None:
        self.n_window = n_window
        self.scale = scale
        self.ridge = ridge
        self.floor = floor
        self.max_dcor_samples = max_dcor_samples
        self.random_state = random_state

    # ------------------------------------------------------------------ helpers
    def _windows(self, X: np.ndarray) -> np.ndarray:
        """Scaled windows (n, m, d)."""
        w = X.reshape(X.shape[0], self.n_window_, self.n_features_per_sample_)
        if self.scale:
            w = (w - self.data_min_) * self.scale_
        return w

    def _effort(self, w: np.ndarray) -> np.ndarray:
        n_a = w.shape[1] - 1
        diff = w[:, -1, :] - w[:, :-1, :].mean(axis=1)
        return (n_a / (n_a + 1.0)) * np.einsum("ni,ij,nj->n", diff, self.precision_, diff)

    # --------------------------------------------------------------------- API
    @fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y) -> WardEffortDetector:
        """Learn scaling, R (on safe windows' last samples) and the threshold (max safe effort)."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        self.classes_, safe = safe_faulty_target(y, "WardEffortDetector")
        self.n_window_, self.n_features_per_sample_ = window_shape(X.shape[1], self.n_window, "WardEffortDetector")
        d = self.n_features_per_sample_
        samples = X.reshape(-1, d)
        if self.scale:
            self.data_min_ = samples.min(axis=0)
            data_range = samples.max(axis=0) - self.data_min_
            self.scale_ = np.where(data_range > 0, 1.0 / np.where(data_range > 0, data_range, 1.0), 1.0)
        w_safe = X[safe].reshape(-1, self.n_window_, d)
        if self.scale:
            w_safe = (w_safe - self.data_min_) * self.scale_
        last = w_safe[:, -1, :]
        if self.max_dcor_samples is not None and last.shape[0] > self.max_dcor_samples:
            rng = check_random_state(self.random_state)
            last = last[np.sort(rng.choice(last.shape[0], self.max_dcor_samples, replace=False))]
        self.correlation_ = distance_correlation_matrix(last)
        self.precision_ = regularized_inverse(self.correlation_, self.ridge, relative=self.floor == "relative")
        self.threshold_ = float(self._effort(w_safe).max())
        return self

    def effort(self, X) -> np.ndarray:
        """Ward effort E_AB of each flattened window (eq. (6))."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return self._effort(self._windows(X))

    def effort_shares(self, X) -> tuple[np.ndarray, np.ndarray]:
        """How the effort of each window splits over the eigendirections of the weight matrix.

        Returns ``(eigenvalues, shares)``: the weight matrix ``precision_``'s eigenvalues
        (ascending, i.e. R's floored eigenvalues inverted) and an (n, d) array whose rows
        sum to 1, the share of each direction in the window's effort (rows of zero effort
        are zero). A share near 1 on one direction means the detector watches one
        combination of features only.
        """
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        w = self._windows(X)
        diff = w[:, -1, :] - w[:, :-1, :].mean(axis=1)
        eigval, eigvec = np.linalg.eigh(self.precision_)
        terms = (diff @ eigvec) ** 2 * eigval
        total = terms.sum(axis=1, keepdims=True)
        return eigval, np.divide(terms, total, out=np.zeros_like(terms), where=total > 0)

    def decision_function(self, X) -> np.ndarray:
        """``threshold_ - E`` (up to one ulp, see module doc): > 0 safe, <= 0 faulty."""
        check_is_fitted(self)
        return np.nextafter(self.threshold_, np.inf) - self.effort(X)

    def predict(self, X) -> np.ndarray:
        """``classes_[1]`` (safe) where the effort is at most the threshold, else ``classes_[0]``."""
        check_is_fitted(self)
        return self.classes_[(self.decision_function(X) > 0).astype(int)]

    def online_scorer(self) -> Callable[[np.ndarray], float]:
        """A lean ``window (n_window, d) -> decision value`` for streaming (no validation).

        Scaling is folded in: the min shift cancels in ``b - mu_A``, only the scale stays.
        """
        check_is_fitted(self)
        m, d = self.n_window_, self.n_features_per_sample_
        weight = (m - 1.0) / m  # n_A / (n_A + 1)
        inv_na = 1.0 / (m - 1)
        scale = self.scale_.copy() if self.scale else np.ones(d)
        # Fold the per-feature scale into the weight matrix: (s*u)^T P (s*u) = u^T (s P s) u.
        precision = np.ascontiguousarray(weight * scale[:, None] * self.precision_ * scale[None, :])
        threshold = float(np.nextafter(self.threshold_, np.inf))

        def score(window: np.ndarray) -> float:
            diff = window[-1] - window[:-1].sum(axis=0) * inv_na
            return threshold - float(diff @ precision @ diff)

        return score

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False  # binary safe/faulty: a multi-class y is refused with a clear error
        tags.classifier_tags.poor_score = True  # a threshold on the safe class alone: 0.5 accuracy on the checks' blobs
        return tags
