"""Time to fall: a regressor of the remaining time ``t_fall - t`` on the detectors' windows.

Training set (:func:`training_rows`): the windows of the falling training trajectories that end
at or after the fault's onset (for an intermittent fault, its second push) and, as every window,
before the fall. Target: ``t_fall - t_end`` clipped at ``horizon`` (s). The clip is where the
fall is taken as not yet decided: further than ``horizon`` from the fall, the windows of a
trajectory that will fall look like those of one that will not (the TLT search finds no
feasible label further out than about 2 s), so the regressor is asked only "at least
``horizon``" there. docs/results.md ("Time to fall") has the measurement behind the default.

The family, chosen by measurement on one fold (docs/results.md): gradient-boosted trees
(scikit-learn's ``HistGradientBoostingRegressor``), as accurate as k-nearest neighbours at the
declarations and the one whose single-window prediction fits the 0.1 ms online budget:
:meth:`TimeToFallRegressor.online_predictor` walks all trees at once with numpy (a k-d tree
query costs about a millisecond of scikit-learn overhead alone).
"""

from __future__ import annotations

from collections.abc import Callable
from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.ensemble import HistGradientBoostingRegressor
from sklearn.utils.validation import check_is_fitted, validate_data

from falldet.learn.labels import trajectory_arrays
from falldet.learn.sklearn_compat import Interval, fit_context, hgb_trees
from falldet.learn.windows import Windows


def time_to_fall(windows: Windows, trajectories: pd.DataFrame) -> np.ndarray:
    """``t_fall - t_end`` of every window (NaN for the windows of trajectories that did not fall)."""
    info = trajectory_arrays(windows.trajectory_id, trajectories)
    return np.where(info["fell"], info["t_fall"] - windows.t_end, np.nan)


def training_rows(windows: Windows, trajectories: pd.DataFrame, trajectory_ids: np.ndarray) -> np.ndarray:
    """Mask of the regressor's training windows: of the given trajectories, falling, ending at or after the onset."""
    info = trajectory_arrays(windows.trajectory_id, trajectories)
    return windows.mask(trajectory_ids) & info["fell"] & (windows.t_end >= info["onset"])


class TimeToFallRegressor(RegressorMixin, BaseEstimator):
    """Gradient-boosted trees on flattened windows predicting the time to fall (s), clipped to ``[0, horizon]``.

    ``horizon``: the targets are clipped there in :meth:`fit` and so are the predictions.
    The other parameters are ``HistGradientBoostingRegressor``'s (no early stopping: the fit
    is deterministic given ``random_state``).
    """

    _parameter_constraints: dict = {
        "horizon": [Interval(Real, 0.0, None, closed="neither")],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "learning_rate": [Interval(Real, 0.0, None, closed="neither")],
        "max_depth": [Interval(Integral, 1, None, closed="left")],
        "max_leaf_nodes": [Interval(Integral, 2, None, closed="left")],
        "l2_regularization": [Interval(Real, 0.0, None, closed="left")],
        "random_state": ["random_state"],
    }

    def __init__(self, horizon: float = 2.5, *, max_iter: int = 300, learning_rate: float = 0.1, max_depth: int = 8,
                 max_leaf_nodes: int = 31, l2_regularization: float = 0.0, random_state: int | None = 0) -> None:
        self.horizon = horizon
        self.max_iter = max_iter
        self.learning_rate = learning_rate
        self.max_depth = max_depth
        self.max_leaf_nodes = max_leaf_nodes
        self.l2_regularization = l2_regularization
        self.random_state = random_state

    @fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y) -> TimeToFallRegressor:
        """Fit on windows ``X`` and their times to fall ``y`` (s, >= 0; clipped at ``horizon``)."""
        X, y = validate_data(self, X, y, dtype=np.float64, y_numeric=True)
        if np.any(y < 0):
            raise ValueError("times to fall must be >= 0 (windows after the fall are not training data)")
        model = HistGradientBoostingRegressor(
            max_iter=self.max_iter, learning_rate=self.learning_rate, max_depth=self.max_depth,
            max_leaf_nodes=self.max_leaf_nodes, l2_regularization=self.l2_regularization,
            early_stopping=False, random_state=self.random_state)
        self.model_ = model.fit(X, np.minimum(y, self.horizon))
        self.n_iter_ = model.n_iter_
        return self

    def predict(self, X) -> np.ndarray:
        """Predicted time to fall (s) of each window, in ``[0, horizon]``."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return np.clip(self.model_.predict(X), 0.0, self.horizon)

    def online_predictor(self) -> Callable[[np.ndarray], float]:
        """A lean ``window (n_window, d) -> predicted time to fall`` for streaming; the value of :meth:`predict`.

        The trees are stacked into flat arrays, split nodes first. Per window every split is
        tested at once (``x[feature] > threshold`` picks each split node's next node; leaves
        point to themselves), then all trees are walked together, one gather per level.
        """
        check_is_fitted(self)
        trees, baseline = hgb_trees(self.model_)
        sizes = np.array([len(nodes) for nodes in trees])
        offsets = np.r_[0, np.cumsum(sizes)[:-1]]
        nodes = np.concatenate(trees)
        base = np.repeat(offsets, sizes)
        leaf = nodes["is_leaf"].astype(bool)
        order = np.r_[np.flatnonzero(~leaf), np.flatnonzero(leaf)]  # new index -> old index
        renumber = np.empty(len(nodes), dtype=np.intp)
        renumber[order] = np.arange(len(nodes))
        split = order[: int((~leaf).sum())]
        left = renumber[nodes["left"][split].astype(np.intp) + base[split]]
        right = renumber[nodes["right"][split].astype(np.intp) + base[split]]
        feature = nodes["feature_idx"][split].astype(np.intp)
        threshold = nodes["num_threshold"][split].copy()
        value = nodes["value"][order].copy()
        roots = renumber[offsets]
        depth = int(nodes["depth"].max())
        following = np.arange(len(nodes))  # leaves keep their own index
        head = following[: len(split)]
        go_right = np.empty(len(split), dtype=bool)
        horizon = float(self.horizon)

        def predict(window: np.ndarray) -> float:
            np.greater(window.reshape(-1)[feature], threshold, out=go_right)
            np.copyto(head, left)
            np.copyto(head, right, where=go_right)
            node = roots
            for _ in range(depth):
                node = following[node]
            return min(max(baseline + float(value[node].sum()), 0.0), horizon)

        return predict


__all__ = ["TimeToFallRegressor", "time_to_fall", "training_rows"]
