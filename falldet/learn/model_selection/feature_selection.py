"""Per-detector feature selection (Section IV, Table III): sequential forward selection scored by lead time.

scikit-learn's :class:`~sklearn.feature_selection.SequentialFeatureSelector` adds, one at a
time, the candidate feature whose cross-validated score is best. Three things adapt it to
windows of per-sample features:

- **Feature-level columns, a cached window tensor.** A feature is ``n_window`` columns of a
  flattened window, and the selector must pick features, not (feature, lag) pairs. So the
  selector is handed a code matrix ``C[r, j] = r * d + j`` (row r, candidate j) and the
  estimator, :class:`WindowSubsetEstimator`, decodes from the columns it is given which rows
  and which features they are, and slices the windows from a shared, cached tensor
  (:class:`WindowCache`: no window is rebuilt or copied per fit).
- **Grouped folds.** The CV splits are grouped by trajectory (``StratifiedGroupKFold``: a
  ``GroupKFold`` that also balances falling and safe trajectories, so that no training part
  lacks a class), precomputed, so the windows of one trajectory never fall on both sides.
- **A lead-time scorer** (:func:`lead_time_score`), not window accuracy: on the held-out
  trajectories it moves the decision threshold to the largest value that meets the
  FPR / FNR bounds and returns the mean lead time there, which is what the training-lead-time
  search maximises (the search moves the boundary by relabelling and refitting; shifting the
  threshold is its cheap stand-in). With no threshold meeting the bounds the score is
  ``-1 - (fpr + fnr)`` at the best one, below every feasible score (a lead time is >= 0).

The surrogate detector is fitted at one fixed training lead time. Selection costs
``k d - k (k - 1) / 2`` candidate sets times the CV folds, so the experiments use the Ward
detector (a closed-form fit) as the surrogate and a seeded subsample of trajectories; see
:func:`select_features`.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, clone
from sklearn.feature_selection import SequentialFeatureSelector
from sklearn.model_selection import StratifiedGroupKFold

from falldet.errors import ConfigError
from falldet.learn.labels import window_labels
from falldet.learn.metrics.outcomes import OutcomeMetrics, outcome_metrics, trajectory_outcomes
from falldet.learn.windows import Windows, unflatten
from falldet.schema import PUSH_FAULT_TYPES


class WindowCache:
    """Windows (as an (n, n_window, d) tensor) and the trajectories table, shared by every fit of a selection.

    ``copy.deepcopy`` (which :func:`sklearn.base.clone` applies to parameters) returns the same
    object: the cache is read-only and large.
    """

    def __init__(self, windows: Windows, trajectories: pd.DataFrame) -> None:
        self.windows = windows
        self.tensor = unflatten(windows.X, windows.n_window)
        self.trajectories = trajectories

    def __deepcopy__(self, memo: dict) -> WindowCache:
        return self

    def decode(self, codes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows and feature positions of a code matrix ``r * d + j``."""
        codes = np.asarray(codes, dtype=np.int64)
        d = self.tensor.shape[2]
        return codes[:, 0] // d, codes[0] % d

    def X(self, codes: np.ndarray) -> np.ndarray:
        """The flattened windows of the coded rows, restricted to the coded features."""
        rows, cols = self.decode(codes)
        return self.tensor[rows][:, :, cols].reshape(len(rows), -1)

    def codes(self) -> np.ndarray:
        """The code matrix of every cached window and feature."""
        n, _, d = self.tensor.shape
        return (np.arange(n)[:, None] * d + np.arange(d)[None, :]).astype(np.float64)


class WindowSubsetEstimator(BaseEstimator):
    """``estimator`` fitted on the cached windows of the coded rows and features (see the module doc)."""

    def __init__(self, estimator: Any = None, cache: WindowCache | None = None) -> None:
        self.estimator = estimator
        self.cache = cache

    def fit(self, codes, y) -> WindowSubsetEstimator:
        """Fit a clone of ``estimator`` on the decoded windows."""
        self.estimator_ = clone(self.estimator).fit(self.cache.X(codes), y)
        return self

    def decision_function(self, codes) -> np.ndarray:
        """The fitted estimator's decision values (> 0 safe) on the decoded windows."""
        return self.estimator_.decision_function(self.cache.X(codes))


def metrics_at_threshold(windows: Windows, decision: np.ndarray, trajectories: pd.DataFrame,
                         threshold: float) -> OutcomeMetrics:
    """Trajectory metrics when a window is faulty at ``decision <= threshold``."""
    outcomes = trajectory_outcomes(windows, decision <= threshold, trajectories, np.unique(windows.trajectory_id))
    return outcome_metrics(outcomes)


def lead_time_score(windows: Windows, decision: np.ndarray, trajectories: pd.DataFrame,
                    max_fpr: float = 0.0, max_fnr: float = 0.0) -> float:
    """Mean lead time at the largest decision threshold meeting the bounds (module doc); ``-1 - (fpr + fnr)`` if none.

    Candidate thresholds: just below each trajectory's smallest decision value (where it
    starts to declare) and at the largest decision value; a larger threshold declares
    earlier, so the largest feasible one gives the longest lead.
    """
    first = pd.Series(decision).groupby(windows.trajectory_id).min()
    starts = first.to_numpy()
    candidates = np.unique(np.r_[np.nextafter(starts, -np.inf), decision.max()])[::-1]
    # The FPR grows with the threshold: skip those with too many safe trajectories declared.
    fell = trajectories.set_index("trajectory_id")["fell"].reindex(first.index).to_numpy(dtype=bool)
    safe_starts = np.sort(starts[~fell])
    allowed = int(np.floor(max_fpr * safe_starts.size + 1e-9))
    if allowed < safe_starts.size:
        candidates = candidates[candidates < safe_starts[allowed]]
    best = np.inf
    for threshold in candidates:
        m = metrics_at_threshold(windows, decision, trajectories, float(threshold))
        if m.meets(max_fpr, max_fnr):
            return float(m.mean_lead_time) if np.isfinite(m.mean_lead_time) else 0.0
        best = min(best, np.nan_to_num(m.fpr) + np.nan_to_num(m.fnr))
    return -1.0 - float(best)


@dataclass(frozen=True)
class SelectionConfig:
    """What a selection depends on (hashed into its cache key with the trajectories it saw)."""

    candidates: tuple[str, ...]
    n_select: int
    training_lead_time: float
    n_splits: int = 3
    max_fpr: float = 0.0
    max_fnr: float = 0.0


def _scorer(cache: WindowCache, cfg: SelectionConfig):
    def score(estimator: WindowSubsetEstimator, codes: np.ndarray, y: np.ndarray) -> float:
        rows, _ = cache.decode(codes)
        held_out = cache.windows.subset(rows)
        return lead_time_score(held_out, estimator.decision_function(codes), cache.trajectories,
                               cfg.max_fpr, cfg.max_fnr)

    return score


def run_selection(estimator: Any, windows: Windows, trajectories: pd.DataFrame, cfg: SelectionConfig) -> list[str]:
    """The ``cfg.n_select`` features forward selection picks from ``cfg.candidates`` on these windows."""
    if not 1 <= cfg.n_select < len(cfg.candidates):
        raise ConfigError(f"n_select must be in [1, {len(cfg.candidates) - 1}] for {len(cfg.candidates)} "
                          f"candidates, got {cfg.n_select}")
    if list(windows.feature_names) != list(cfg.candidates):
        raise ConfigError("the windows' features must be the candidates, in order")
    cache = WindowCache(windows, trajectories)
    codes = cache.codes()
    y = window_labels(windows, trajectories, cfg.training_lead_time)
    fell = trajectories.set_index("trajectory_id")["fell"].reindex(windows.trajectory_id).to_numpy(dtype=bool)
    splits = list(StratifiedGroupKFold(n_splits=cfg.n_splits).split(codes, fell, groups=windows.trajectory_id))
    sfs = SequentialFeatureSelector(WindowSubsetEstimator(estimator, cache), n_features_to_select=cfg.n_select,
                                    direction="forward", scoring=_scorer(cache, cfg), cv=splits,
                                    n_jobs=1)  # the fan-out is over folds and fault types (select_for_folds)
    sfs.fit(codes, y)
    return [cfg.candidates[j] for j in np.flatnonzero(sfs.get_support())]


def selection_key(cfg: SelectionConfig, estimator: Any, trajectory_ids: np.ndarray, dataset: str) -> str:
    """A hash of everything the selection depends on: settings, surrogate, data set and trajectories."""
    payload = json.dumps({"cfg": asdict(cfg), "estimator": repr(estimator), "dataset": dataset,
                          "ids": np.sort(np.asarray(trajectory_ids)).tolist()}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def select_features(
    estimator: Any,
    windows: Windows,
    trajectories: pd.DataFrame,
    cfg: SelectionConfig,
    *,
    cache_dir: Path | None = None,
    dataset: str = "",
) -> tuple[list[str], bool]:
    """``(features, from_cache)``: :func:`run_selection`, its answer saved as JSON in ``cache_dir`` and reused."""
    ids = np.unique(windows.trajectory_id)
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / f"{selection_key(cfg, estimator, ids, dataset)}.json"
        if path.exists():
            return list(json.loads(path.read_text(encoding="utf-8"))["features"]), True
    chosen = run_selection(estimator, windows, trajectories, cfg)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"features": chosen, "config": asdict(cfg), "estimator": repr(estimator),
                                   "n_trajectories": int(ids.size)}, indent=2), encoding="utf-8")
        tmp.replace(path)
    return chosen, False


def subsample_trajectories(ids: Sequence[int] | np.ndarray, trajectories: pd.DataFrame, n: int | None,
                           seed: int) -> np.ndarray:
    """At most ``n`` of ``ids``, stratified by outcome, from a seeded generator (None or enough: all)."""
    ids = np.sort(np.asarray(ids))
    if n is None or ids.size <= n:
        return ids
    fell = trajectories.set_index("trajectory_id")["fell"].reindex(ids).to_numpy(dtype=bool)
    rng = np.random.default_rng(seed)
    n_fell = int(round(n * fell.mean()))
    picked = np.r_[rng.choice(ids[fell], n_fell, replace=False), rng.choice(ids[~fell], n - n_fell, replace=False)]
    return np.sort(picked)




def select_for_folds(
    estimator: Any,
    features_df: pd.DataFrame,
    trajectories: pd.DataFrame,
    folds: Sequence[Any],
    n_select: dict[str, int],
    settings: SelectionConfig,
    ecfg: Any,
    *,
    n_window: int,
    max_trajectories: int | None,
    cache_dir: Path | None = None,
    dataset: str = "",
) -> dict[int, dict[str, list[str]]]:
    """Per fold and fault type (``n_select``'s keys), the features chosen on the fold's train + val trajectories.

    Only those trajectories' samples (of that fault type, at most ``max_trajectories`` of
    them, seeded by ``ecfg.seed`` and the fold) are windowed, as the evaluation windows them
    (``ecfg``'s sample selection, every ``ecfg.train_stride``-th window): the fold's test
    trajectories never reach the selection. Jobs run on the active :func:`falldet.parallel.parallel_backend`.
    """
    from joblib import delayed

    from falldet.learn.evaluation import prepare_windows
    from falldet.learn.windows import thin_windows
    from falldet.parallel import run_jobs

    kinds = trajectories.set_index("trajectory_id")["fault_type"]
    jobs, keys = [], []
    for split in folds:
        seen = np.concatenate([split.train, split.val])
        for kind, k in n_select.items():
            family = PUSH_FAULT_TYPES if kind == "abrupt" else (kind,)  # the abrupt detector also sees intermittent
            ids = subsample_trajectories(seen[kinds.reindex(seen).isin(family).to_numpy()], trajectories,
                                         max_trajectories, ecfg.seed + split.fold)
            rows = features_df[features_df["trajectory_id"].isin(ids)]
            windows = thin_windows(prepare_windows(rows, trajectories, ecfg, feature_names=settings.candidates,
                                                   n_window=n_window), ecfg.train_stride)
            cfg = SelectionConfig(**(asdict(settings) | {"n_select": k}))
            jobs.append(delayed(select_features)(estimator, windows, trajectories, cfg, cache_dir=cache_dir,
                                                 dataset=dataset))
            keys.append((split.fold, kind))
    results = list(run_jobs(jobs))  # on the active falldet.parallel back end (sequential outside one)
    chosen: dict[int, dict[str, list[str]]] = {}
    for (fold, kind), (names, _) in zip(keys, results, strict=True):
        chosen.setdefault(fold, {})[kind] = names
    return chosen


__all__ = [
    "SelectionConfig",
    "WindowCache",
    "WindowSubsetEstimator",
    "lead_time_score",
    "metrics_at_threshold",
    "run_selection",
    "select_features",
    "select_for_folds",
    "selection_key",
    "subsample_trajectories",
]
