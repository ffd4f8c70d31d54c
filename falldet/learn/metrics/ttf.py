"""Time to fall per fold: fit the regressor, predict the test falls, score it at each detector's declarations.

Per fold (:func:`evaluate_ttf`): a :class:`~falldet.learn.ttf.TimeToFallRegressor` is fitted on
the training rows (:func:`~falldet.learn.ttf.training_rows`) of the fold's training and
validation trajectories (the regressor has no setting to choose on validation data; the test
trajectories stay unseen) and predicts every window of the fold's falling test trajectories
from the onset on: the window table (``fold, trajectory_id, fault_type, t_end, ttf_true, ttf_pred``).

The same loop runs any regressor on any windows (``regressor``): with ``detectors=[..., cnn]``
and ``ttf.cnn_head=true`` the pipeline also runs the CNN time-to-fall head
(:func:`make_cnn_head`, a :class:`~falldet.learn.detectors.cnn.CNNRegressor`) on the CNN's
raw-signal windows, on the same rows (same selection, same training and test windows), with its
predictions clipped to ``[0, horizon]`` as the trees' are, and scores it at the same declarations.

Per detector, on its test predictions:

- :func:`attach_ttf`: ``ttf_at_declare``, the prediction of the declaring window, for the
  falling trajectories declared in time (TP); NaN for every other row;
- :func:`declaration_errors`: the error ``predicted - actual`` (actual: ``t_fall - t_declare``,
  not clipped) per fold and fault type: its mean, the mean, median and maximum of its absolute
  value, and the mean predicted and actual leads (their difference, the "Standing Tall" figure,
  is the mean error);
- :func:`rest_of_fall`: the same errors on every window from the declaration to the fall, per
  ``bin_width`` (0.1 s) of actual remaining time.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from joblib import delayed
from sklearn.base import clone

from falldet.learn.config import CNNConfig, TTFConfig
from falldet.learn.detectors.cnn import CNNRegressor
from falldet.learn.model_selection.splits import FoldSplit
from falldet.learn.ttf import TimeToFallRegressor, time_to_fall, training_rows
from falldet.learn.windows import Windows, check_trajectories
from falldet.parallel import run_jobs

#: The window table's columns.
WINDOW_COLUMNS: tuple[str, ...] = ("fold", "trajectory_id", "fault_type", "t_end", "ttf_true", "ttf_pred")
#: The fields of one row of errors (at the declarations or in one bin of remaining time).
ERROR_FIELDS: tuple[str, ...] = ("n", "mean_error", "mean_abs_error", "median_abs_error", "max_abs_error",
                                 "mean_predicted", "mean_actual")


def make_regressor(tcfg: TTFConfig, seed: int) -> TimeToFallRegressor:
    """The unfitted regressor of the ``ttf`` settings."""
    return TimeToFallRegressor(tcfg.horizon, max_iter=tcfg.max_iter, learning_rate=tcfg.learning_rate,
                               max_depth=tcfg.max_depth, max_leaf_nodes=tcfg.max_leaf_nodes, random_state=seed)


def make_cnn_head(ccfg: CNNConfig, n_window: int, seed: int) -> CNNRegressor:
    """The unfitted CNN time-to-fall head: the CNN detector's network and training settings (``cnn.*``)."""
    return CNNRegressor(n_window, n_conv=ccfg.n_conv, n_filters=ccfg.n_filters, kernel_size=ccfg.kernel_size,
                        hidden=ccfg.hidden, n_epochs=ccfg.n_epochs, batch_size=ccfg.batch_size,
                        learning_rate=ccfg.learning_rate, alpha=ccfg.alpha, random_state=seed)


@dataclass
class TTFFold:
    """One fold's regressor, its test window table and its costs (``fit_s``, training windows)."""

    fold: int
    model: TimeToFallRegressor | CNNRegressor | None
    windows: pd.DataFrame
    n_train: int
    fit_s: float


@dataclass
class TTFRun:
    """The regressor of every fold and their test window tables."""

    folds: list[TTFFold]
    config: TTFConfig

    @property
    def models(self) -> dict[int, TimeToFallRegressor | CNNRegressor]:
        return {f.fold: f.model for f in self.folds if f.model is not None}

    @property
    def windows(self) -> pd.DataFrame:
        """Every fold's window table, concatenated."""
        return pd.concat([f.windows for f in self.folds], ignore_index=True)


def _fit_fold(windows: Windows, trajectories: pd.DataFrame, split: FoldSplit, tcfg: TTFConfig,
              regressor: TimeToFallRegressor | CNNRegressor) -> TTFFold:
    """Fit a clone of ``regressor`` on the fold's train + validation falls (targets clipped at the horizon), predict
    its test falls, clipped to ``[0, horizon]`` (runs in a worker)."""
    start = time.perf_counter()
    ttf = time_to_fall(windows, trajectories)
    train = training_rows(windows, trajectories, np.concatenate([split.train, split.val]))
    test = training_rows(windows, trajectories, split.test)
    target = np.minimum(ttf[train], tcfg.horizon)
    model = clone(regressor).fit(windows.X[train], target) if train.any() else None
    fit_s = time.perf_counter() - start
    kind = trajectories.set_index("trajectory_id")["fault_type"]
    table = pd.DataFrame({
        "fold": split.fold, "trajectory_id": windows.trajectory_id[test],
        "fault_type": kind.reindex(windows.trajectory_id[test]).to_numpy(), "t_end": windows.t_end[test],
        "ttf_true": ttf[test],
        "ttf_pred": np.clip(model.predict(windows.X[test]), 0.0, tcfg.horizon) if model is not None and test.any()
        else np.nan})
    return TTFFold(split.fold, model, table[list(WINDOW_COLUMNS)], int(train.sum()), fit_s)


def evaluate_ttf(windows: Windows, trajectories: pd.DataFrame, folds: Sequence[FoldSplit], tcfg: TTFConfig,
                 seed: int = 0, regressor: TimeToFallRegressor | CNNRegressor | None = None) -> TTFRun:
    """Per fold (on the active :mod:`falldet.parallel` back end), the regressor and its test window table.

    ``regressor``: the unfitted estimator each fold clones (default: :func:`make_regressor` of ``tcfg``).
    """
    check_trajectories(trajectories)
    regressor = make_regressor(tcfg, seed) if regressor is None else regressor
    results = run_jobs(delayed(_fit_fold)(windows, trajectories, split, tcfg, regressor) for split in folds)
    return TTFRun(list(results), tcfg)


def attach_ttf(predictions: pd.DataFrame, window_table: pd.DataFrame) -> pd.DataFrame:
    """``predictions`` with ``ttf_at_declare`` filled: the declaring window's prediction for TP rows, else NaN."""
    keys = ["fold", "trajectory_id", "t_end"]
    lookup = window_table.set_index(keys)["ttf_pred"]
    if lookup.index.has_duplicates:
        raise ValueError("the window table lists a window twice")
    rows = pd.MultiIndex.from_arrays([predictions["fold"], predictions["trajectory_id"], predictions["t_declare"]])
    found = lookup.reindex(rows).to_numpy(dtype=float)
    out = predictions.copy()
    out["ttf_at_declare"] = np.where(predictions["outcome"].to_numpy() == "TP", found, np.nan)
    return out


def error_stats(predicted: np.ndarray, actual: np.ndarray) -> dict[str, float]:
    """:data:`ERROR_FIELDS` of predictions against actual times to fall (NaN when empty)."""
    predicted, actual = np.asarray(predicted, dtype=float), np.asarray(actual, dtype=float)
    if predicted.size == 0:
        return {"n": 0} | {k: float("nan") for k in ERROR_FIELDS[1:]}
    err = predicted - actual
    return {"n": int(err.size), "mean_error": float(err.mean()), "mean_abs_error": float(np.abs(err).mean()),
            "median_abs_error": float(np.median(np.abs(err))), "max_abs_error": float(np.abs(err).max()),
            "mean_predicted": float(predicted.mean()), "mean_actual": float(actual.mean())}


def _by_fault_type(table: pd.DataFrame, predicted: str, actual: str) -> dict[str, dict[str, float]]:
    """:func:`error_stats` of all rows (``all``) and of each fault type's."""
    out = {"all": error_stats(table[predicted], table[actual])}
    for kind, rows in table.groupby("fault_type", sort=True):
        out[str(kind)] = error_stats(rows[predicted], rows[actual])
    return out


def declaration_errors(predictions: pd.DataFrame) -> dict[str, Any]:
    """The errors at the declarations of one detector: per fold and pooled, each by fault type, and the fold means.

    ``summary``: fold means of the mean absolute error and of ``|mean predicted - mean actual lead|``
    (``lead_error``), the largest absolute error, over the folds' TPs (all fault types).
    """
    tp = predictions[predictions["outcome"] == "TP"].assign(
        actual=lambda d: d["t_fall"] - d["t_declare"])
    folds = []
    for fold, rows in tp.groupby("fold", sort=True):
        stats = _by_fault_type(rows, "ttf_at_declare", "actual")
        folds.append({"fold": int(fold), "lead_error": abs(stats["all"]["mean_error"])} | stats)
    frame = pd.DataFrame([{"mae": f["all"]["mean_abs_error"], "lead_error": f["lead_error"],
                           "max": f["all"]["max_abs_error"]} for f in folds])
    summary = {"n_folds": len(folds),
               "mean_abs_error": float(frame["mae"].mean()) if len(frame) else float("nan"),
               "lead_error": float(frame["lead_error"].mean()) if len(frame) else float("nan"),
               "max_abs_error": float(frame["max"].max()) if len(frame) else float("nan")}
    return {"folds": folds, "pooled": _by_fault_type(tp, "ttf_at_declare", "actual"), "summary": summary}


def after_declaration(predictions: pd.DataFrame, window_table: pd.DataFrame) -> pd.DataFrame:
    """The windows from each TP's declaration to its fall (the window table's rows, of this detector's TPs)."""
    tp = predictions.loc[predictions["outcome"] == "TP", ["fold", "trajectory_id", "t_declare"]]
    rows = window_table.merge(tp, on=["fold", "trajectory_id"], how="inner")
    return rows[rows["t_end"] >= rows["t_declare"]].drop(columns="t_declare").reset_index(drop=True)


def rest_of_fall(predictions: pd.DataFrame, window_table: pd.DataFrame, bin_width: float = 0.1) -> pd.DataFrame:
    """Errors on the windows after each TP's declaration, per ``bin_width`` of actual time to fall and fault type.

    Columns ``fault_type`` (``all`` first), ``ttf_from``, ``ttf_to`` (the bin, s) and :data:`ERROR_FIELDS`.
    """
    rows = after_declaration(predictions, window_table)
    rows = rows.assign(bin=np.floor(rows["ttf_true"].to_numpy(dtype=float) / bin_width).astype(int))
    out = []
    for kind, part in [("all", rows), *rows.groupby("fault_type", sort=True)]:
        for b, cell in part.groupby("bin", sort=True):
            out.append({"fault_type": str(kind), "ttf_from": round(b * bin_width, 10),
                        "ttf_to": round((b + 1) * bin_width, 10)} | error_stats(cell["ttf_pred"], cell["ttf_true"]))
    return pd.DataFrame(out, columns=["fault_type", "ttf_from", "ttf_to", *ERROR_FIELDS])


def ttf_results(predictions: pd.DataFrame, window_table: pd.DataFrame, bin_width: float = 0.1) -> dict[str, Any]:
    """A detector's ``ttf`` entry of results.json: :func:`declaration_errors` and the :func:`rest_of_fall` table."""
    return declaration_errors(predictions) | {
        "rest_of_fall": rest_of_fall(predictions, window_table, bin_width).to_dict(orient="records")}


__all__ = [
    "ERROR_FIELDS",
    "TTFFold",
    "TTFRun",
    "WINDOW_COLUMNS",
    "after_declaration",
    "attach_ttf",
    "declaration_errors",
    "error_stats",
    "evaluate_ttf",
    "make_cnn_head",
    "make_regressor",
    "rest_of_fall",
    "ttf_results",
]
