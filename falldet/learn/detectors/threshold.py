"""One-feature baseline: threshold the change of one feature over the last few samples of a window.

It is the simplest detector that could work on this data (on noise-free abrupt pushes
the change of ``v_com_x`` over the three samples after the push separates the falls),
and it sits beside the paper's detectors so that their lead time can be read against it.

For each feature ``j`` of a window, the change is ``c_j = x_last,j - x_(last - span),j``.
``fit`` picks, for each feature and each direction (rise or drop), the threshold just
beyond the most extreme change seen on a *safe* training window, so that no safe
training window is flagged; it keeps the feature and direction that flag the most
faulty training windows. The FPR / FNR bounds are then met, as for the other
detectors, by the training-lead-time search that chooses the labels.

``decision_function`` is ``s (threshold_ - c_j)`` (``s`` = +1 for a rise, -1 for a drop),
up to one float ulp: > 0 safe (``classes_[1]``), <= 0 faulty, the sign convention of
every falldet detector.
"""

from __future__ import annotations

from collections.abc import Callable
from numbers import Integral

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from falldet.learn.detectors.windowed import safe_faulty_target, window_shape
from falldet.learn.sklearn_compat import Interval, fit_context


class ThresholdDetector(ClassifierMixin, BaseEstimator):
    """Threshold on the change of one feature over ``span`` samples; labels ``classes_[1]`` safe, ``[0]`` faulty.

    Parameters
    ----------
    n_window : int or None, default=None
        Samples per window; each row of X is ``n_window`` samples of
        ``n_features_in_ / n_window`` features, oldest first. ``None``: the whole row is
        one window of single-feature samples (the experiments pass 10).
    span : int, default=3
        Samples over which the change is taken (the last sample minus the one ``span``
        before it); clipped to the window (``n_window - 1``).
    feature : int or None, default=None
        Index of the feature to threshold (within a sample); None chooses it in ``fit``.
    """

    _parameter_constraints: dict = {
        "n_window": [Interval(Integral, 2, None, closed="left"), None],
        "span": [Interval(Integral, 1, None, closed="left")],
        "feature": [Interval(Integral, 0, None, closed="left"), None],
    }

    def __init__(self, n_window: int | None = None, *, span: int = 3, feature: int | None = None) -> None:
        self.n_window = n_window
        self.span = span
        self.feature = feature

    def _changes(self, X: np.ndarray) -> np.ndarray:
        """(n, d) change of every feature over the span, from flattened windows."""
        w = X.reshape(X.shape[0], self.n_window_, self.n_features_per_sample_)
        return w[:, -1, :] - w[:, -1 - self.span_, :]

    @fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y) -> ThresholdDetector:
        """Choose the feature, direction and threshold (see the module doc)."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        self.classes_, safe = safe_faulty_target(y, "ThresholdDetector")
        self.n_window_, self.n_features_per_sample_ = window_shape(X.shape[1], self.n_window, "ThresholdDetector")
        self.span_ = min(self.span, self.n_window_ - 1)
        if self.feature is not None and self.feature >= self.n_features_per_sample_:
            raise ValueError(f"feature={self.feature} but a sample has {self.n_features_per_sample_} features")
        change = self._changes(X)
        candidates = range(self.n_features_per_sample_) if self.feature is None else [self.feature]
        best: tuple[int, int, float, int] | None = None  # (flagged, feature, threshold, sign); ties: first
        for j in candidates:
            for sign in (1, -1):  # +1: a rise beyond the threshold is faulty; -1: a drop
                signed = sign * change[:, j]
                threshold = float(signed[safe].max())
                flagged = int((signed[~safe] > threshold).sum())
                if best is None or flagged > best[0]:
                    best = (flagged, j, threshold, sign)
        _, self.feature_, self.threshold_, self.sign_ = best
        return self

    def decision_function(self, X) -> np.ndarray:
        """``s (threshold_ - c)`` (one ulp above the threshold, so the safe extreme is safe): > 0 safe."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        signed = self.sign_ * self._changes(X)[:, self.feature_]
        return np.nextafter(self.threshold_, np.inf) - signed

    def predict(self, X) -> np.ndarray:
        """``classes_[1]`` (safe) where the decision is positive, else ``classes_[0]``."""
        check_is_fitted(self)
        return self.classes_[(self.decision_function(X) > 0).astype(int)]

    def online_scorer(self) -> Callable[[np.ndarray], float]:
        """A lean ``window (n_window, d) -> decision value`` for streaming (no validation)."""
        check_is_fitted(self)
        j, back, sign = self.feature_, -1 - self.span_, float(self.sign_)
        threshold = float(np.nextafter(self.threshold_, np.inf))

        def score(window: np.ndarray) -> float:
            return threshold - sign * float(window[-1, j] - window[back, j])

        return score

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        # A binary safe/faulty detector: multi-class targets are rejected with a clear error.
        tags.classifier_tags.multi_class = False
        # One feature's change within a row: on the checks' blob problems (no time structure)
        # it is not expected to match a discriminative classifier's accuracy.
        tags.classifier_tags.poor_score = True
        return tags
