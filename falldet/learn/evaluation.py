"""The evaluation loop (Sections II.D, III.C, III.D): per fold, choose the TLT, fit, score the test set.

Typical use from an experiment::

    feats = compute_features(samples, robot)
    cfg = EvalConfig(n_monitor=1, seed=0)
    windows = prepare_windows(feats, trajectories, cfg, feature_names=FEATURES_MAIN, n_window=10)
    svm = evaluate_detector("svm", SVMDetector(C=10), windows, trajectories, cfg)  # windows shared by detectors
    svm.folds[0].metrics.fpr, svm.predictions, svm.models, svm.summary.mean_lead_time, svm.to_dict()

The pieces live beside it: :mod:`~falldet.learn.metrics.outcomes` (declarations, outcomes, rates),
:mod:`~falldet.learn.model_selection.splits` (folds) and :mod:`~falldet.learn.model_selection.tlt_search`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd
from joblib import delayed
from tqdm import tqdm

from falldet.errors import ConfigError
from falldet.learn.config import EvalConfig
from falldet.learn.detectors.support_edge import SupportEdgeRule
from falldet.learn.labels import window_labels
from falldet.learn.metrics.outcomes import OutcomeMetrics, faulty_from_decision, outcome_metrics, trajectory_outcomes
from falldet.learn.model_selection.rule_search import fit_with_number, search_rule_number
from falldet.learn.model_selection.splits import FoldSplit, split_folds
from falldet.learn.model_selection.tlt_search import new_detector, search_training_lead_time
from falldet.learn.windows import Windows, check_trajectories, make_windows, select_samples, thin_windows
from falldet.parallel import run_jobs
from falldet.schema import PREDICTION_COLUMNS

log = logging.getLogger(__name__)


def prepare_windows(
    features_df: pd.DataFrame,
    trajectories: pd.DataFrame,
    cfg: EvalConfig,
    *,
    feature_names: Sequence[str],
    n_window: int,
) -> Windows:
    """Select samples (transient cut, safe 6 s, incipient from onset, before the fall) and window them.

    A trajectory too short for one window gets none: the metrics count it as never
    declared (FN if it fell, TN if safe).
    """
    kept = select_samples(
        features_df,
        trajectories,
        t_transient=cfg.t_transient,
        safe_duration=cfg.safe_duration,
        incipient_from_onset=cfg.incipient_from_onset,
    )
    return make_windows(kept, feature_names, n_window, on_short="drop")


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class FoldTiming:
    """Wall times (s) of one fold: ``search_s`` (the whole TLT search, 0 at a fixed TLT), ``n_fits`` and
    ``fit_s`` / ``score_s`` (summed over the search's fits, or the single fit at a fixed TLT), ``test_s``
    (scoring the test set), ``total_s``; ``n_train_windows`` after thinning."""

    fold: int
    search_s: float
    n_fits: int
    fit_s: float
    score_s: float
    n_train_windows: int
    test_s: float
    total_s: float

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (timings.json)."""
        return asdict(self)


@dataclass
class FoldResult:
    """One fold: the chosen TLT, the test metrics, outcomes and decisions, the search table and the model.

    ``model`` is None when the (fixed) TLT labels one class only; ``search`` is None at a fixed TLT.
    """

    fold: int
    training_lead_time: float
    tlt_feasible: bool
    metrics: OutcomeMetrics
    outcomes: pd.DataFrame = field(repr=False)
    decisions: pd.DataFrame = field(repr=False)
    search: pd.DataFrame | None = field(repr=False)
    model: Any = field(repr=False)
    timing: FoldTiming

    def to_dict(self) -> dict[str, Any]:
        """The fold's entry of results.json: ``fold, training_lead_time, tlt_feasible`` and the metrics."""
        return {"fold": self.fold, "training_lead_time": self.training_lead_time,
                "tlt_feasible": self.tlt_feasible} | self.metrics.to_dict()


@dataclass(frozen=True)
class Summary:
    """Fold means (and population standard deviations) of the TLT, rates and lead time; the lead time
    pooled over every test TP; whether every fold's TLT met the bounds."""

    n_folds: int
    training_lead_time: float
    training_lead_time_std: float
    fpr: float
    fpr_std: float
    fnr: float
    fnr_std: float
    early_alarm_rate: float
    early_alarm_rate_std: float
    mean_lead_time: float
    mean_lead_time_std: float
    lead_time_pooled: float
    all_feasible: bool

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the ``summary`` of results.json)."""
        return asdict(self)


@dataclass
class Evaluation:
    """Everything :func:`evaluate_detector` produces for one detector.

    ``predictions`` holds one row per test trajectory (:data:`~falldet.schema.PREDICTION_COLUMNS`);
    ``feature_names`` and ``n_window`` are those of the windows evaluated.
    """

    detector: str
    folds: list[FoldResult]
    predictions: pd.DataFrame = field(repr=False)
    summary: Summary
    config: EvalConfig
    feature_names: tuple[str, ...]
    n_window: int

    @property
    def models(self) -> dict[int, Any]:
        """The fitted detector of each fold that has one, by fold number."""
        return {f.fold: f.model for f in self.folds if f.model is not None}

    @property
    def timings(self) -> list[FoldTiming]:
        """Each fold's wall times."""
        return [f.timing for f in self.folds]

    @cached_property
    def decisions(self) -> pd.DataFrame:
        """The decision value of every test window (``detector, fold, trajectory_id, t_end, decision``)."""
        return pd.concat([f.decisions for f in self.folds], ignore_index=True)

    @cached_property
    def tlt_search(self) -> pd.DataFrame:
        """Every TLT tried, per fold (empty at a fixed TLT)."""
        tables = [f.search for f in self.folds if f.search is not None]
        return pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready ``{"folds": [...], "summary": {...}, "config": {...}}`` (a detector's entry of results.json)."""
        config = {"features": list(self.feature_names), "n_window": self.n_window} | self.config.to_dict()
        return {"folds": [f.to_dict() for f in self.folds], "summary": self.summary.to_dict(), "config": config}


def summarize(folds: Sequence[FoldResult], predictions: pd.DataFrame) -> Summary:
    """Fold averages of the rates and lead time, plus the lead time pooled over all test TPs."""
    frame = pd.DataFrame([f.to_dict() for f in folds])
    tp = predictions[predictions["outcome"] == "TP"]
    lead = (tp["t_fall"] - tp["t_declare"]).to_numpy(dtype=float)
    stats: dict[str, float] = {}
    for name in ("training_lead_time", "fpr", "fnr", "early_alarm_rate", "mean_lead_time"):
        stats[name] = float(frame[name].mean()) if len(frame) else float("nan")
        stats[f"{name}_std"] = float(frame[name].std(ddof=0)) if len(frame) else float("nan")
    return Summary(
        n_folds=len(frame),
        **stats,
        lead_time_pooled=float(lead.mean()) if lead.size else float("nan"),
        all_feasible=bool(frame["tlt_feasible"].all()) if len(frame) else False,
    )


# ----------------------------------------------------------------------------- the loop
def evaluate_detector(
    name: str,
    make_detector: Any,
    windows: Windows,
    trajectories: pd.DataFrame,
    cfg: EvalConfig | None = None,
    *,
    folds: Sequence[FoldSplit] | None = None,
    progress: bool = False,
) -> Evaluation:
    """Per fold: choose the TLT on train+val (or use ``cfg.training_lead_time``), then score the test trajectories.

    ``make_detector`` is an unfitted estimator (cloned per fit) or a zero-argument
    factory; ``windows`` (from :func:`prepare_windows`) and ``folds`` may be shared
    between detectors. An estimator with an ``n_window`` parameter must agree with the
    windows'.
    The fold's model is the one fitted on the training set at the chosen TLT. Folds run
    on the active :func:`falldet.parallel.parallel_backend` (same results as sequential: every fit is seeded);
    ``progress`` shows a tqdm bar over folds.

    A fixed TLT whose training labels hold a single class (TLT = 0 labels no window
    faulty, see :mod:`falldet.learn.labels`) trains no detector: that fold has no model,
    NaN decision values, never declares (FPR 0, FNR 1) and ``tlt_feasible=False``, so a
    sweep over TLT includes its left end instead of failing.
    """
    cfg = cfg if cfg is not None else EvalConfig()
    check_trajectories(trajectories)
    n_window = make_detector.get_params().get("n_window") if hasattr(make_detector, "get_params") else None
    if n_window is not None and n_window != windows.n_window:
        raise ConfigError(f"the detector's n_window={n_window} differs from the windows' n_window={windows.n_window}")
    folds = (
        list(folds)
        if folds is not None
        else split_folds(trajectories, cfg.n_folds, val_fraction=cfg.val_fraction, seed=cfg.seed)
    )
    jobs = (delayed(_evaluate_fold)(name, make_detector, windows, trajectories, split, cfg) for split in folds)
    if len(folds) == 1:
        results = (job[0](*job[1], **job[2]) for job in jobs)
    else:  # on the active falldet.parallel back end (sequential outside one)
        results = run_jobs(jobs)
    fold_results: list[FoldResult] = []
    for r in tqdm(results, total=len(folds), desc=f"{name} folds", unit="fold", disable=not progress):
        fold_results.append(r)
        if r.model is None:
            log.warning("%s fold %d: TLT %.2f s labels one class only; no detector, no declaration",
                        name, r.fold, r.training_lead_time)
        log.info("%s fold %d: TLT %.2f s, fpr %.3f, fnr %.3f, lead %.3f s (%.1f s)", name, r.fold,
                 r.training_lead_time, r.metrics.fpr, r.metrics.fnr, r.metrics.mean_lead_time, r.timing.total_s)
    pred = pd.concat([r.outcomes for r in fold_results], ignore_index=True)
    pred = pred.assign(ttf_at_declare=np.nan)[list(PREDICTION_COLUMNS)]  # filled by learn.ttf_metrics (eval.ttf)
    return Evaluation(
        detector=name,
        folds=fold_results,
        predictions=pred,
        summary=summarize(fold_results, pred),
        config=cfg,
        feature_names=windows.feature_names,
        n_window=windows.n_window,
    )


def _evaluate_fold(
    name: str, make_detector: Any, windows: Windows, trajectories: pd.DataFrame, split: FoldSplit, cfg: EvalConfig
) -> FoldResult:
    """One fold: TLT search (or fixed TLT; a model-based rule: its number) and fit on train, then the test
    outcomes (runs in a worker)."""
    start = time.perf_counter()
    train = thin_windows(windows.for_trajectories(split.train), cfg.train_stride)
    eval_ids = np.concatenate([split.train, split.val])
    fit = _fit_fold(make_detector, train, windows.for_trajectories(eval_ids), trajectories, eval_ids, cfg)
    tested = time.perf_counter()
    outcomes, decisions = _score_test(name, fit.model, windows, trajectories, split, cfg.n_monitor)
    test_s = time.perf_counter() - tested
    timing = FoldTiming(fold=split.fold, search_s=fit.search_s, n_fits=fit.n_fits, fit_s=fit.fit_s,
                        score_s=fit.score_s, n_train_windows=len(train), test_s=test_s,
                        total_s=time.perf_counter() - start)
    return FoldResult(
        fold=split.fold,
        training_lead_time=fit.tlt,
        tlt_feasible=fit.feasible,
        metrics=outcome_metrics(outcomes),
        outcomes=outcomes.assign(detector=name, fold=split.fold),
        decisions=decisions,
        search=fit.search.assign(fold=split.fold) if fit.search is not None else None,
        model=fit.model,
        timing=timing,
    )


@dataclass
class _FoldFit:
    """What choosing and fitting one fold's model gives: its TLT (NaN for a model-based rule), feasibility,
    model (None: one-class labels), the search table and the costs."""

    tlt: float
    feasible: bool
    model: Any
    search: pd.DataFrame | None
    search_s: float
    n_fits: int
    fit_s: float
    score_s: float


def _fit_fold(make_detector: Any, train: Windows, evaluation: Windows, trajectories: pd.DataFrame,
              eval_ids: np.ndarray, cfg: EvalConfig) -> _FoldFit:
    """A model-based rule: its number on train + validation (:mod:`~falldet.learn.model_selection.rule_search`),
    or as given; any other detector: the TLT search, or the fixed TLT's labels."""
    start = time.perf_counter()
    detector = new_detector(make_detector)
    if isinstance(detector, SupportEdgeRule):
        if getattr(detector, detector.parameter) is None:
            rule = search_rule_number(detector, evaluation, trajectories, eval_ids, cfg, train)
            return _FoldFit(float("nan"), rule.feasible, rule.model, rule.table, rule.search_s, 1, 0.0, rule.search_s)
        model = fit_with_number(detector, getattr(detector, detector.parameter), train, trajectories)
        return _FoldFit(float("nan"), True, model, None, 0.0, 1, time.perf_counter() - start, 0.0)
    if cfg.training_lead_time is None:
        search = search_training_lead_time(make_detector, train, evaluation, trajectories, eval_ids, cfg)
        table = search.table
        return _FoldFit(search.tlt, search.feasible, search.model, table, time.perf_counter() - start,
                        int((table["fit_s"] > 0).sum()), float(table["fit_s"].sum()), float(table["score_s"].sum()))
    tlt = float(cfg.training_lead_time)
    y = window_labels(train, trajectories, tlt)
    feasible = np.unique(y).size == 2
    model = detector.fit(train.X, y) if feasible else None
    return _FoldFit(tlt, feasible, model, None, 0.0, int(feasible), time.perf_counter() - start, 0.0)


def _score_test(name: str, model: Any, windows: Windows, trajectories: pd.DataFrame, split: FoldSplit,
                n_monitor: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The outcomes of the fold's test trajectories and the decision value of each of their windows (``model``
    None: NaN, never declared)."""
    test = windows.for_trajectories(split.test)
    decision = model.decision_function(test.X) if model is not None else np.full(len(test), np.nan)
    outcomes = trajectory_outcomes(test, faulty_from_decision(decision), trajectories, split.test,
                                   n_monitor=n_monitor)
    decisions = pd.DataFrame(
        {"detector": name, "fold": split.fold, "trajectory_id": test.trajectory_id, "t_end": test.t_end,
         "decision": decision}
    )
    return outcomes, decisions


def evaluate_transfer(
    trained: Evaluation,
    windows: Windows,
    trajectories: pd.DataFrame,
    folds: Sequence[FoldSplit],
) -> Evaluation:
    """Each fold's model of ``trained`` (fitted, TLT chosen, on another data set) scored on the test part of the
    fold of the same number of ``folds``, the split of this data set.

    Tested on the trajectories of this data set's own evaluation, fold by fold, so the rates and lead
    times read beside its in-domain ones (same test sets, same oracle). The windows must have the
    trained detector's features and length. Fold timings hold the test scoring only.
    """
    check_trajectories(trajectories)
    if windows.feature_names != trained.feature_names or windows.n_window != trained.n_window:
        raise ConfigError(f"the windows ({list(windows.feature_names)}, n_window={windows.n_window}) differ from "
                          f"those {trained.detector} was trained on ({list(trained.feature_names)}, "
                          f"n_window={trained.n_window})")
    by_fold = {f.fold: f for f in trained.folds}
    missing = [s.fold for s in folds if s.fold not in by_fold]
    if missing:
        raise ConfigError(f"{trained.detector} has no trained fold {missing} (trained on folds {sorted(by_fold)})")
    results = []
    for split in folds:
        source, start = by_fold[split.fold], time.perf_counter()
        outcomes, decisions = _score_test(trained.detector, source.model, windows, trajectories, split,
                                          trained.config.n_monitor)
        test_s = time.perf_counter() - start
        timing = FoldTiming(fold=split.fold, search_s=0.0, n_fits=0, fit_s=0.0, score_s=0.0,
                            n_train_windows=source.timing.n_train_windows, test_s=test_s, total_s=test_s)
        results.append(FoldResult(fold=split.fold, training_lead_time=source.training_lead_time,
                                  tlt_feasible=source.tlt_feasible, metrics=outcome_metrics(outcomes),
                                  outcomes=outcomes.assign(detector=trained.detector, fold=split.fold),
                                  decisions=decisions, search=None, model=source.model, timing=timing))
    pred = pd.concat([r.outcomes for r in results], ignore_index=True).assign(ttf_at_declare=np.nan)
    pred = pred[list(PREDICTION_COLUMNS)]  # no time to fall across robots
    return Evaluation(detector=trained.detector, folds=results, predictions=pred, summary=summarize(results, pred),
                      config=trained.config, feature_names=trained.feature_names, n_window=trained.n_window)


__all__ = [
    "Evaluation",
    "FoldResult",
    "FoldTiming",
    "Summary",
    "evaluate_detector",
    "evaluate_transfer",
    "prepare_windows",
    "summarize",
]
