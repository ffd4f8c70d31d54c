"""Fault-type identifier (Section IV): tells, window by window, whether an abrupt push has happened.

The paper does not say which labels or features its identifier uses; these are ours.

Labels. What the composite detector needs from the identifier is *when to switch* to the
abrupt-fault detector, and the switch latches. So the identifier only has to recognise the
push itself:

- ``ABRUPT`` (1): a window of an abrupt trajectory whose samples span part of the push,
  ``t_end > onset`` and ``t_start < onset + duration`` (a first difference of the window
  covers part of the push interval);
- ``INCIPIENT`` (0): every window of an incipient trajectory, and the windows of an abrupt
  trajectory that end at or before its push;
- ``UNLABELLED`` (-1): windows of an abrupt trajectory that start after its push ended.
  They are left out of training and accuracy: by then the switch has latched, so the
  identifier's answer there is never used, and such a window (a robot recovering or
  falling) looks like an incipient one, which would only blur the boundary.

An intermittent trajectory is labelled as an abrupt one relative to its second push
(``onset``, the fault); the windows spanning its first push (``first_onset``) are
UNLABELLED too: they look like a push but are not the fault, so neither class fits them.
At run time the identifier may switch there, which routes the trajectory to the abrupt
detector early; that detector trains on all windows of abrupt and intermittent trajectories.

Features. A 0.075 s abrupt push of 324-896 N on the torso changes the CoM velocity by
0.3-0.9 m/s, and the angular momenta with it, within 1-3 samples (0.03 s); a 40-82 N
incipient push changes ``v_com_x`` by at most 0.03 m/s per sample. So the identifier reads,
for each of a few rate features (default ``v_com_x``, ``L_com``, ``v_torso_angle``), the
largest absolute first difference inside the window: a jump statistic, insensitive to the
push direction and to where in the window the jump is. A logistic regression on these
(standardised, balanced classes: push windows are rare) gives a linear rule that streams
as one dot product per sample.
"""

from __future__ import annotations

from collections.abc import Callable
from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler
from sklearn.utils.validation import check_is_fitted, validate_data

from falldet.errors import DatasetError
from falldet.learn.metrics.outcomes import declaration_times
from falldet.learn.sklearn_compat import Interval, fit_context
from falldet.learn.windows import Windows, check_trajectories, unflatten
from falldet.schema import PUSH_FAULT_TYPES

ABRUPT, INCIPIENT, UNLABELLED = 1, 0, -1


def identifier_labels(windows: Windows, trajectories: pd.DataFrame) -> np.ndarray:
    """ABRUPT / INCIPIENT / UNLABELLED of each window (see the module doc)."""
    check_trajectories(trajectories)
    info = trajectories.set_index("trajectory_id")
    tid = windows.trajectory_id
    missing = np.setdiff1d(np.unique(tid), info.index.to_numpy())
    if missing.size:
        raise DatasetError(f"windows of trajectories not in the trajectories table: {missing[:5].tolist()}")
    abrupt = info["fault_type"].reindex(tid).isin(PUSH_FAULT_TYPES).to_numpy(dtype=bool)
    onset = info["onset"].astype(float).reindex(tid).to_numpy(dtype=float)
    duration = info["duration"].astype(float).reindex(tid).to_numpy(dtype=float)
    end = onset + duration
    first = (info["first_onset"].astype(float).reindex(tid).to_numpy(dtype=float) if "first_onset" in info
             else np.full(len(tid), np.nan))  # NaN except for intermittent faults
    with np.errstate(invalid="ignore"):
        during = abrupt & (windows.t_end > onset) & (windows.t_start < end)
        after = abrupt & (windows.t_start >= end)
        first_push = abrupt & (windows.t_end > first) & (windows.t_start < first + duration)
    return np.select([during, after | first_push], [ABRUPT, UNLABELLED], INCIPIENT)


def jump_features(X: np.ndarray, n_window: int) -> np.ndarray:
    """(n, n_window * d) flattened windows -> (n, d): each feature's largest |first difference| in the window."""
    w = unflatten(X, n_window)
    return np.abs(np.diff(w, axis=1)).max(axis=1)


class FaultTypeIdentifier(ClassifierMixin, BaseEstimator):
    """Logistic regression on the window's jump features; ``decision_function > 0`` means abrupt (class 1).

    ``n_window`` samples per flattened window (each row ``n_window`` samples of
    ``n_features_in_ / n_window`` features, oldest first); ``C`` the inverse regularisation.
    """

    _parameter_constraints: dict = {
        "n_window": [Interval(Integral, 2, None, closed="left")],
        "C": [Interval(Real, 0.0, None, closed="neither")],
    }

    def __init__(self, n_window: int = 10, *, C: float = 1.0) -> None:
        self.n_window = n_window
        self.C = C

    @fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y) -> FaultTypeIdentifier:
        """Fit on flattened windows and ABRUPT / INCIPIENT labels (UNLABELLED rows must be dropped first)."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        if not np.isin(y, (ABRUPT, INCIPIENT)).all():
            raise DatasetError("identifier labels must be ABRUPT (1) or INCIPIENT (0); drop UNLABELLED windows")
        if np.unique(y).size < 2:
            raise DatasetError("the identifier needs both abrupt and incipient windows to train")
        z = jump_features(X, self.n_window)
        self.scaler_ = StandardScaler().fit(z)
        self.classifier_ = LogisticRegression(C=self.C, class_weight="balanced", max_iter=1000)
        self.classifier_.fit(self.scaler_.transform(z), y)
        self.classes_ = self.classifier_.classes_
        return self

    def decision_function(self, X) -> np.ndarray:
        """> 0: abrupt (a push is in the window), <= 0: incipient."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return self.classifier_.decision_function(self.scaler_.transform(jump_features(X, self.n_window)))

    def predict(self, X) -> np.ndarray:
        """ABRUPT (1) or INCIPIENT (0)."""
        return np.where(self.decision_function(X) > 0, ABRUPT, INCIPIENT)

    def online_scorer(self) -> Callable[[np.ndarray], float]:
        """``window (n_window, d) -> decision value`` without scikit-learn's per-call validation."""
        check_is_fitted(self)
        coef = self.classifier_.coef_[0] / self.scaler_.scale_
        intercept = float(self.classifier_.intercept_[0] - coef @ self.scaler_.mean_)

        def score(window: np.ndarray) -> float:
            return float(coef @ np.abs(np.diff(window, axis=0)).max(axis=0)) + intercept

        return score


def identification_times(windows: Windows, decision: np.ndarray) -> pd.Series:
    """Per trajectory, the end time of the first window the identifier calls abrupt (absent: never)."""
    return declaration_times(windows, np.asarray(decision) > 0, n_monitor=1)


def switched(windows: Windows, t_identify: pd.Series) -> np.ndarray:
    """Windows at or after their trajectory's identification time: the abrupt detector's (latched)."""
    t_id = t_identify.reindex(windows.trajectory_id).to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        return windows.t_end >= t_id


def identifier_report(
    windows: Windows, decision: np.ndarray, trajectories: pd.DataFrame, period: float
) -> dict[str, float | int]:
    """Window accuracy (labelled windows) and the identification of each trajectory.

    "Abrupt" here means abrupt and intermittent trajectories (onset: the second push; an
    intermittent one identified at its first push counts as early).
    ``delay_s`` is ``t_identify - onset`` over abrupt trajectories identified at or after
    their onset; ``delay_samples`` counts the samples from the first one after the onset to
    the identifying one (1: identified at the first sample after the push began).
    ``n_abrupt_missed`` are never identified, ``n_abrupt_early`` identified before the push,
    ``n_incipient_switched`` incipient trajectories switched to the abrupt detector.
    """
    labels = identifier_labels(windows, trajectories)
    used = labels != UNLABELLED
    predicted = np.where(np.asarray(decision) > 0, ABRUPT, INCIPIENT)
    t_id = identification_times(windows, decision)
    info = trajectories.set_index("trajectory_id").reindex(np.unique(windows.trajectory_id))
    abrupt = info[info["fault_type"].isin(PUSH_FAULT_TYPES)]
    t_abrupt = t_id.reindex(abrupt.index).to_numpy(dtype=float)
    onset = abrupt["onset"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(t_abrupt) & (t_abrupt >= onset)
        early = np.isfinite(t_abrupt) & (t_abrupt < onset)
    delay = t_abrupt[ok] - onset[ok]
    # Samples in (onset, t_identify]: with a regular period, ceil of the delay over the period (1 at least).
    samples = np.maximum(1, np.ceil(delay / period - 1e-9)).astype(int) if delay.size else np.zeros(0, int)
    incipient_ids = info.index[info["fault_type"] == "incipient"]
    nan = float("nan")
    return {
        "accuracy": float((predicted[used] == labels[used]).mean()) if used.any() else nan,
        "n_windows": int(used.sum()),
        "n_abrupt": len(abrupt),
        "n_abrupt_identified": int(ok.sum()),
        "n_abrupt_missed": int((~np.isfinite(t_abrupt)).sum()),
        "n_abrupt_early": int(early.sum()),
        "n_incipient": len(incipient_ids),
        "n_incipient_switched": int(t_id.index.isin(incipient_ids).sum()),
        "delay_mean_s": float(delay.mean()) if delay.size else nan,
        "delay_max_s": float(delay.max()) if delay.size else nan,
        "delay_mean_samples": float(samples.mean()) if samples.size else nan,
        "delay_max_samples": int(samples.max()) if samples.size else 0,
    }


__all__ = [
    "ABRUPT",
    "INCIPIENT",
    "UNLABELLED",
    "FaultTypeIdentifier",
    "identification_times",
    "identifier_labels",
    "identifier_report",
    "jump_features",
    "switched",
]
