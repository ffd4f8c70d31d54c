"""Training-lead-time search (Section III.C): the largest TLT on a grid whose detector meets the bounds.

Two parts:

- a feasibility check ``feasible(i) -> bool`` over the grid indices ``0 .. n - 1`` (TLT
  ascending): fit a detector at the i-th TLT, score train + validation, compare FPR and
  FNR with their bounds. Each call fits a detector, so the caller memoises it;
- strategies that choose which indices to check, each returning the largest feasible
  index it found, or None when it found none:

  - :func:`top_down`: from the top, stop at the first feasible index (exact);
  - :func:`grid`: every index (exact, and gives the whole FPR/FNR curve);
  - :func:`coarse_to_fine`: every ``factor``-th index from the top, then bisection above
    the best feasible one. Exact when the feasible indices form an interval (as they do
    when FPR grows and FNR falls with the TLT): a coarse point inside the interval leads
    the bisection to its upper end, none inside means a full scan. When the feasible set
    is not an interval it still returns a feasible index, but maybe not the largest: the
    highest feasible coarse point, then the bisection between it and the coarse point
    above stops at a step from feasible to infeasible, which need not be the last one.

:func:`search_training_lead_time` composes them: it builds the memoised check (trials
whose labels repeat an earlier trial's reuse its result), runs the configured strategy,
and, when nothing is feasible, falls back to the TLT minimising FPR + FNR.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import clone

from falldet.errors import ConfigError
from falldet.learn.config import EvalConfig, SearchStrategy
from falldet.learn.labels import FAULTY, trajectory_arrays, window_labels
from falldet.learn.metrics.outcomes import OutcomeMetrics, faulty_from_decision, outcome_metrics, trajectory_outcomes
from falldet.learn.windows import Windows

#: ``feasible(i)``: does the detector trained at the i-th grid TLT meet the bounds?
Feasibility = Callable[[int], bool]


# ----------------------------------------------------------------------------- strategies
def top_down(feasible: Feasibility, n: int) -> int | None:
    """The first feasible index scanning down from ``n - 1``."""
    for i in range(n - 1, -1, -1):
        if feasible(i):
            return i
    return None


def grid(feasible: Feasibility, n: int) -> int | None:
    """The largest feasible index, checking every index."""
    best = None
    for i in range(n):
        if feasible(i):
            best = i
    return best


def coarse_to_fine(feasible: Feasibility, n: int, factor: int) -> int | None:
    """Every ``factor``-th index from the top (and 0), then bisection above the best feasible one.

    Nothing feasible on the coarse points: a full :func:`top_down` scan (the coarse
    points are checked again, which costs nothing when ``feasible`` is memoised).
    """
    top = n - 1
    coarse = sorted(set(range(top, -1, -factor)) | {0})  # aligned on the top: no near-duplicate there
    best = next((i for i in reversed(coarse) if feasible(i)), None)
    if best is None:
        return top_down(feasible, n)
    # Between the best feasible coarse point and the next (infeasible) one, feasibility is
    # a step from feasible to infeasible when the feasible set is an interval.
    lo, hi = best, min((c for c in coarse if c > best), default=best + 1)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if feasible(mid):
            lo = mid
        else:
            hi = mid
    return lo


def strategy(cfg: EvalConfig) -> Callable[[Feasibility, int], int | None]:
    """The strategy ``cfg.search`` names, as ``(feasible, n) -> index or None``."""
    strategies: dict[SearchStrategy, Callable[[Feasibility, int], int | None]] = {
        SearchStrategy.top_down: top_down,
        SearchStrategy.grid: grid,
        SearchStrategy.coarse_to_fine: partial(coarse_to_fine, factor=cfg.coarse_factor),
    }
    return strategies[cfg.search]


def tlt_grid(cfg: EvalConfig) -> np.ndarray:
    """The candidate training lead times, ascending: 0, tlt_step, ... up to tlt_max."""
    n = int(np.floor(cfg.tlt_max / cfg.tlt_step + 1e-9))
    return np.round(np.arange(n + 1) * cfg.tlt_step, 10)


# ----------------------------------------------------------------------------- the feasibility check
def new_detector(make_detector: Any) -> Any:
    """A fresh unfitted detector from an estimator (cloned) or a zero-argument factory."""
    if hasattr(make_detector, "get_params"):
        return clone(make_detector)
    return make_detector()


@dataclass
class Trial:
    """One checked TLT: its train + validation metrics (None: one-class labels, no detector) and costs."""

    tlt: float
    metrics: OutcomeMetrics | None
    n_train_faulty: int
    feasible: bool
    fit_s: float = 0.0  # wall time of this trial's fit (0 when its labels repeat an earlier trial's)
    score_s: float = 0.0  # wall time of scoring train + validation

    def row(self) -> dict[str, Any]:
        """The trial's row of the search table (tlt_search.csv)."""
        nan = float("nan")
        rates = self.metrics.to_dict() if self.metrics is not None else {"fpr": nan, "fnr": nan, "mean_lead_time": nan}
        return ({"tlt": self.tlt, "feasible": self.feasible} | rates
                | {"n_train_faulty": self.n_train_faulty, "fit_s": self.fit_s, "score_s": self.score_s})


class Trials:
    """The memoised feasibility check of one fold: fit on ``train`` at the i-th TLT, score ``evaluation``.

    A TLT whose labels equal an earlier trial's gets that trial's result without a fit; one
    whose labels hold a single class trains no detector and is infeasible. The model of
    the highest feasible TLT fitted so far is kept, so the search rarely refits.
    """

    def __init__(
        self,
        make_detector: Any,
        train: Windows,
        evaluation: Windows,
        trajectories: pd.DataFrame,
        eval_ids: np.ndarray,
        cfg: EvalConfig,
    ) -> None:
        self.tlts = tlt_grid(cfg)
        self._make_detector = make_detector
        self._train, self._evaluation = train, evaluation
        self._trajectories, self._eval_ids, self._cfg = trajectories, eval_ids, cfg
        self._info = trajectory_arrays(train.trajectory_id, trajectories)
        self.trials: dict[int, Trial] = {}
        self._by_labels: dict[bytes, Trial] = {}
        self._kept: tuple[int, Any] | None = None

    def labels(self, i: int) -> np.ndarray:
        """Training window labels at the i-th TLT."""
        return window_labels(self._train, self._trajectories, float(self.tlts[i]), info=self._info)

    def run(self, i: int) -> Trial:
        """The trial at grid index i (checked once)."""
        if i in self.trials:
            return self.trials[i]
        tlt = float(self.tlts[i])
        y = self.labels(i)
        key = y.tobytes()
        n_faulty = int((y == FAULTY).sum())
        model = None
        if key in self._by_labels:  # same labels as another TLT: same detector, same result
            prev = self._by_labels[key]
            trial = Trial(tlt, prev.metrics, prev.n_train_faulty, prev.feasible)
        elif np.unique(y).size < 2:
            trial = Trial(tlt, None, n_faulty, False)
        else:
            start = time.perf_counter()
            model = new_detector(self._make_detector).fit(self._train.X, y)
            fitted = time.perf_counter()
            faulty = faulty_from_decision(model.decision_function(self._evaluation.X))
            outcomes = trajectory_outcomes(self._evaluation, faulty, self._trajectories, self._eval_ids,
                                           n_monitor=self._cfg.n_monitor)
            metrics = outcome_metrics(outcomes)
            trial = Trial(tlt, metrics, n_faulty, metrics.meets(self._cfg.max_fpr, self._cfg.max_fnr),
                          fit_s=fitted - start, score_s=time.perf_counter() - fitted)
        self._by_labels.setdefault(key, trial)
        self.trials[i] = trial
        if trial.feasible and model is not None and (self._kept is None or i > self._kept[0]):
            self._kept = (i, model)
        return trial

    def feasible(self, i: int) -> bool:
        """The feasibility check the strategies call."""
        return self.run(i).feasible

    def model(self, i: int) -> Any:
        """The detector trained at the i-th TLT: the kept one, or a new fit."""
        if self._kept is not None and self._kept[0] == i:
            return self._kept[1]
        y = self.labels(i)
        if np.unique(y).size < 2:
            raise ConfigError("no training lead time gives both safe and faulty training windows")
        return new_detector(self._make_detector).fit(self._train.X, y)

    def table(self) -> pd.DataFrame:
        """Every trial, in TLT order."""
        return pd.DataFrame([t.row() for _, t in sorted(self.trials.items())])


# ----------------------------------------------------------------------------- the search
@dataclass
class TLTSearch:
    """Result of the training-lead-time search of one fold."""

    tlt: float
    feasible: bool
    model: Any
    table: pd.DataFrame = field(repr=False)


def search_training_lead_time(
    make_detector: Any,
    train: Windows,
    evaluation: Windows,
    trajectories: pd.DataFrame,
    eval_ids: np.ndarray,
    cfg: EvalConfig,
) -> TLTSearch:
    """Largest TLT on the grid whose detector (fitted on ``train``) meets the FPR/FNR bounds on ``eval_ids``.

    If no TLT is feasible, every TLT is tried and the one minimising fpr + fnr is taken
    (largest on ties; a one-class TLT counts as infinitely bad), with ``feasible`` False.
    """
    trials = Trials(make_detector, train, evaluation, trajectories, eval_ids, cfg)
    n = len(trials.tlts)
    best = strategy(cfg)(trials.feasible, n)
    feasible = best is not None
    if best is None:
        for i in range(n):
            trials.run(i)

        def badness(i: int) -> tuple[float, float]:
            m = trials.trials[i].metrics
            total = np.inf if m is None else m.fpr + m.fnr
            return (np.inf if not np.isfinite(total) else total, -trials.tlts[i])

        best = min(trials.trials, key=badness)
    return TLTSearch(tlt=float(trials.tlts[best]), feasible=feasible, model=trials.model(best), table=trials.table())


__all__ = [
    "Feasibility",
    "TLTSearch",
    "Trial",
    "Trials",
    "coarse_to_fine",
    "grid",
    "new_detector",
    "search_training_lead_time",
    "strategy",
    "tlt_grid",
    "top_down",
]
