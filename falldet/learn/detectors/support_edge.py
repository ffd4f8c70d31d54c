"""The model-based predictors a roboticist tries first: rules on the support's edge, with one tuned number each.

Each reads windows of one per-sample feature of :mod:`falldet.learn.support` (foot lengths) and
turns a window into a *risk* ``r`` (larger: nearer a fall); a window is faulty when
``r > theta``. The three rules:

- :class:`CapturePointDetector` (Pratt et al. 2006; Hof 2005): ``r`` is the capture point's
  distance past the support's edge at the window's last sample (``xcom_past_edge``); a fall is
  predicted when it exceeds the **margin** ``theta`` (foot lengths, >= 0).
- :class:`EdgeTimeDetector` (Hof's temporal margin of stability): the time ``tau`` the capture
  point needs, at its current velocity (the last two samples' difference over ``period``), to
  reach the edge (0 once past it, :data:`TAU_CAP` when it does not approach); a fall is
  predicted when ``tau`` drops below the **bound** (s): ``r = -tau``, ``theta = -bound``.
- :class:`CopEdgeDetector` (the ZMP criterion's loss of balance: the foot's roll begins): the
  centre of pressure has stayed within the **distance** (foot lengths) of the toe or heel for
  the last ``dwell`` samples, ``r = -max(cop_to_edge over the last dwell samples)``,
  ``theta = -distance``.

Tuning: with the parameter None, ``fit`` puts ``theta`` at the largest risk of a *safe*
training window (no safe training window is flagged), the margin at no less than 0. As for
the one-feature baseline, the labels come from the training-lead-time search: a longer
training lead time labels more of a fall's early windows faulty, leaves fewer safe windows,
lowers ``theta`` and declares earlier, so the search over the training lead time is a search
over the rule's number, under the same FPR / FNR bounds on train + validation as every
detector's. A number given is used as is (no tuning).

``decision_function`` is ``nextafter(theta, inf) - r``: > 0 safe (``classes_[1]``), <= 0 faulty.
"""

from __future__ import annotations

from collections.abc import Callable
from numbers import Integral, Real
from typing import ClassVar

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from falldet.learn.detectors.windowed import safe_faulty_target
from falldet.learn.sklearn_compat import Interval, fit_context

#: s: the time to the edge of a capture point that does not approach it (a finite stand-in for infinity).
TAU_CAP = 10.0

_N_WINDOW = [Interval(Integral, 1, None, closed="left"), None]
_NON_NEGATIVE = [Interval(Real, 0.0, None, closed="left"), None]


class SupportEdgeRule(ClassifierMixin, BaseEstimator):
    """A threshold on a window's risk at the support's edge (module doc); labels ``classes_[1]`` safe.

    Subclasses set :attr:`feature` (the one per-sample feature of their windows),
    :attr:`parameter` (their tuned number's name) and :meth:`_risk`, and convert between the
    number and ``theta`` (:meth:`theta_of`, :meth:`number_of`). A row of X is ``n_window``
    samples of that feature, oldest first (``n_window=None``: the whole row).
    """

    feature: ClassVar[str]
    parameter: ClassVar[str]
    unit: ClassVar[str] = "foot lengths"  # the number's

    def _risk(self, w: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """(n,) risk of each window (n, m) of the feature."""
        raise NotImplementedError

    def theta_of(self, number: float) -> float:
        """``theta`` of the rule's number (the margin, bound or distance)."""
        return -number

    def number_of(self, theta: float) -> float:
        """The rule's number of a ``theta`` (the inverse of :meth:`theta_of`)."""
        return -theta

    def _windows(self, X: np.ndarray) -> np.ndarray:
        return X if self.n_window is None else X.reshape(X.shape[0], self.n_window)

    def risk(self, X: np.ndarray) -> np.ndarray:
        """(n,) risk of each flattened window (no fit needed): what the rule compares with ``theta``."""
        return self._risk(self._windows(np.asarray(X, dtype=float)))

    @fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y) -> SupportEdgeRule:
        """``theta`` at the largest risk of a safe window, or of the number given (module doc)."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        name = type(self).__name__
        self.classes_, safe = safe_faulty_target(y, name)
        if self.n_window is not None and X.shape[1] != self.n_window:
            raise ValueError(f"{name} reads windows of one feature ({self.feature}): n_features = {X.shape[1]}, "
                             f"not n_window={self.n_window}")
        number = getattr(self, self.parameter)
        if number is None:
            theta = float(self._risk(self._windows(X))[safe].max())
            number = max(self.number_of(theta), 0.0)
        self.theta_ = self.theta_of(float(number))
        setattr(self, f"{self.parameter}_", float(number))
        return self

    def decision_function(self, X) -> np.ndarray:
        """``nextafter(theta_, inf) - risk`` (the safe extreme one ulp safe): > 0 safe."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return np.nextafter(self.theta_, np.inf) - self._risk(self._windows(X))

    def predict(self, X) -> np.ndarray:
        """``classes_[1]`` (safe) where the decision is positive, else ``classes_[0]``."""
        check_is_fitted(self)
        return self.classes_[(self.decision_function(X) > 0).astype(int)]

    def online_scorer(self) -> Callable[[np.ndarray], float]:
        """A lean ``window (n_window, 1) -> decision value`` for streaming (no validation)."""
        check_is_fitted(self)
        threshold = float(np.nextafter(self.theta_, np.inf))

        def score(window: np.ndarray) -> float:
            return threshold - float(self._risk(window.reshape(1, -1))[0])

        return score

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False  # safe / faulty only
        # One quantity of the support's physics: on the checks' blob problems it is not a classifier.
        tags.classifier_tags.poor_score = True
        return tags


class CapturePointDetector(SupportEdgeRule):
    """A fall when the capture point is past the support's edge by more than ``margin`` foot lengths.

    Parameters
    ----------
    n_window : int or None, default=None
        Samples of ``xcom_past_edge`` per window (the rule reads the last).
    margin : float >= 0 or None, default=None
        Foot lengths past the toe (or behind the heel); None: tuned in ``fit`` (module doc).
    """

    feature = "xcom_past_edge"
    parameter = "margin"
    _parameter_constraints: dict = {"n_window": _N_WINDOW, "margin": _NON_NEGATIVE}

    def __init__(self, n_window: int | None = None, *, margin: float | None = None) -> None:
        self.n_window = n_window
        self.margin = margin

    def _risk(self, w: np.ndarray) -> np.ndarray:
        return w[:, -1]

    def theta_of(self, number: float) -> float:
        return number

    def number_of(self, theta: float) -> float:
        return theta


class EdgeTimeDetector(SupportEdgeRule):
    """A fall when the capture point would reach the support's edge, at its current velocity, within ``bound`` s.

    Parameters
    ----------
    n_window : int or None, default=None
        Samples of ``xcom_past_edge`` per window, at least 2 (the rule reads the last two).
    bound : float >= 0 or None, default=None
        Seconds; None: tuned in ``fit`` (module doc).
    period : float > 0, default=0.03
        Seconds between samples (the data set's record period).
    """

    feature = "xcom_past_edge"
    parameter = "bound"
    unit = "s"
    _parameter_constraints: dict = {"n_window": [Interval(Integral, 2, None, closed="left"), None],
                                    "bound": _NON_NEGATIVE, "period": [Interval(Real, 0.0, None, closed="neither")]}

    def __init__(self, n_window: int | None = None, *, bound: float | None = None, period: float = 0.03) -> None:
        self.n_window = n_window
        self.bound = bound
        self.period = period

    def _risk(self, w: np.ndarray) -> np.ndarray:
        """``-tau``: ``tau = -d / d'`` inside the support and approaching (``d`` = ``xcom_past_edge`` < 0), 0 past
        the edge, :data:`TAU_CAP` otherwise; ``d'`` from the last two samples."""
        if w.shape[1] < 2:
            raise ValueError(f"EdgeTimeDetector needs windows of at least 2 samples (n_features = {w.shape[1]})")
        d = w[:, -1]
        rate = (w[:, -1] - w[:, -2]) / self.period
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(rate > 0, -d / rate, TAU_CAP)
        tau = np.where(d >= 0, 0.0, np.clip(tau, 0.0, TAU_CAP))
        return -tau


class CopEdgeDetector(SupportEdgeRule):
    """A fall when the centre of pressure has been within ``distance`` foot lengths of the toe or heel for the
    last ``dwell`` samples.

    Parameters
    ----------
    n_window : int or None, default=None
        Samples of ``cop_to_edge`` per window (the rule reads the last ``dwell``, at most the window).
    distance : float >= 0 or None, default=None
        Foot lengths from the edge; None: tuned in ``fit`` (module doc).
    dwell : int >= 1, default=3
        Consecutive samples at the edge (clipped to the window).
    """

    feature = "cop_to_edge"
    parameter = "distance"
    _parameter_constraints: dict = {"n_window": _N_WINDOW, "distance": _NON_NEGATIVE,
                                    "dwell": [Interval(Integral, 1, None, closed="left")]}

    def __init__(self, n_window: int | None = None, *, distance: float | None = None, dwell: int = 3) -> None:
        self.n_window = n_window
        self.distance = distance
        self.dwell = dwell

    def _risk(self, w: np.ndarray) -> np.ndarray:
        return -w[:, -min(self.dwell, w.shape[1]):].max(axis=1)


#: The model-based detectors by their experiment name.
SUPPORT_EDGE_DETECTORS: dict[str, type[SupportEdgeRule]] = {
    "capture_point": CapturePointDetector, "edge_time": EdgeTimeDetector, "cop_edge": CopEdgeDetector}

__all__ = ["SUPPORT_EDGE_DETECTORS", "TAU_CAP", "CapturePointDetector", "CopEdgeDetector", "EdgeTimeDetector",
           "SupportEdgeRule"]
