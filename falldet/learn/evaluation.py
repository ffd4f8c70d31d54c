"""Folds, training-lead-time search and trajectory-level metrics (Sections II.D, III.C, III.D).

Typical use from an experiment::

    feats = compute_features(samples, robot)
    cfg = EvalConfig(n_window=10, n_monitor=1, seed=0)
    windows = prepare_windows(feats, trajectories, cfg)            # shared by all detectors
    svm = evaluate_detector("svm", SVMDetector(C=10), feats, trajectories, cfg, windows=windows)
    svm.folds, svm.predictions, svm.models, svm.summary

Metrics, per trajectory, from the windows' decisions (faulty = decision value <= 0):

- the declaration is the end time of the first window completing ``n_monitor``
  consecutive faulty windows (it latches: later windows do not matter);
- a falling trajectory is TP when declared before ``t_fall`` and, for an abrupt fault,
  at or after its onset; a declaration before the abrupt onset is ``'early'`` (a false
  alarm: the latched reaction happens before anything is wrong); never declared is FN;
- a safe trajectory is FP when declared at all, else TN.

Choice: ``fnr = (FN + early) / n_fall`` -- an early alarm is a failure to predict *that*
fall, so it counts against the FNR too; ``early_alarm_rate = early / n_fall`` reports it
separately. ``fpr = FP / n_safe``. Lead time ``t_fall - t_declare`` averaged over TPs.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from sklearn.base import clone
from sklearn.model_selection import StratifiedKFold, train_test_split
from tqdm import tqdm

from falldet.errors import ConfigError, DatasetError
from falldet.learn.features import FEATURES_MAIN
from falldet.learn.labels import FAULTY, SAFE, trajectory_arrays, window_labels
from falldet.learn.windows import Windows, _check_trajectories, make_windows, select_samples
from falldet.schema import PREDICTION_COLUMNS

log = logging.getLogger(__name__)

OUTCOMES: tuple[str, ...] = ("TP", "FN", "early", "FP", "TN")


@dataclass(frozen=True)
class EvalConfig:
    """Everything the evaluation needs besides the data and the detector (defaults: the paper's)."""

    features: tuple[str, ...] = FEATURES_MAIN
    n_window: int = 10
    n_monitor: int = 1
    n_folds: int = 5
    #: Fraction of the non-test trajectories used for validation (0.25 of 80 % = 20 %: a 60/20/20 split).
    val_fraction: float = 0.25
    seed: int = 0
    max_fpr: float = 0.0
    max_fnr: float = 0.0
    #: Fixed training lead time (s); None searches [0, tlt_max] on a grid of tlt_step.
    tlt: float | None = None
    tlt_max: float = 2.0
    tlt_step: float = 0.03
    #: "top_down": scan the grid from tlt_max down, stop at the first feasible value (exact grid answer);
    #: "grid": evaluate every grid value (exact, and gives the whole FPR/FNR curve);
    #: "coarse_to_fine": every coarse_factor-th value from the top, then bisect above the best feasible one
    #: (exact when the feasible TLTs form an interval at least one coarse step wide).
    search: Literal["top_down", "grid", "coarse_to_fine"] = "top_down"
    coarse_factor: int = 5
    t_transient: float = 2.0
    safe_duration: float | None = 6.0
    incipient_from_onset: bool = True
    on_short: Literal["raise", "drop"] = "drop"
    #: Fit on every train_stride-th window of each training trajectory (1: all, as the paper); scoring
    #: (validation, test) always uses every window.
    train_stride: int = 1
    #: Folds evaluated in parallel (joblib processes; -1: all cores).
    n_jobs: int = 1

    def __post_init__(self) -> None:
        if self.n_monitor < 1 or self.n_window < 1 or self.n_folds < 2:
            raise ConfigError("need n_monitor >= 1, n_window >= 1, n_folds >= 2")
        if self.train_stride < 1 or self.n_jobs == 0:
            raise ConfigError(f"need train_stride >= 1 and n_jobs != 0, got {self.train_stride}, {self.n_jobs}")
        if not 0 < self.val_fraction < 1:
            raise ConfigError(f"val_fraction must be in (0, 1), got {self.val_fraction}")
        if self.tlt_step <= 0 or self.tlt_max < 0:
            raise ConfigError("need tlt_step > 0 and tlt_max >= 0")
        if self.search not in ("top_down", "grid", "coarse_to_fine"):
            raise ConfigError(f"unknown search {self.search!r}")
        object.__setattr__(self, "features", tuple(self.features))

    def tlt_grid(self) -> np.ndarray:
        """The candidate training lead times, ascending, 0 .. tlt_max."""
        n = int(np.floor(self.tlt_max / self.tlt_step + 1e-9))
        return np.round(np.arange(n + 1) * self.tlt_step, 10)


# ----------------------------------------------------------------------------- declarations and metrics
def faulty_run_lengths(faulty: np.ndarray, trajectory_id: np.ndarray) -> np.ndarray:
    """Length of the run of consecutive faulty windows ending at each window (0 if safe), per trajectory.

    Windows of one trajectory must be contiguous and in time order (as :class:`Windows`).
    """
    f = np.asarray(faulty, dtype=bool).astype(np.int64)
    tid = np.asarray(trajectory_id)
    if f.size == 0:
        return f
    start = np.r_[True, tid[1:] != tid[:-1]]
    c = np.cumsum(f)
    reset = start | (f == 0)
    base = np.maximum.accumulate(np.where(reset, c - f, 0))
    return c - base


def declaration_index(faulty: Sequence[bool] | np.ndarray, n_monitor: int = 1) -> int:
    """Index of the window at which a single trajectory's declaration latches, or -1."""
    run = faulty_run_lengths(np.asarray(faulty, dtype=bool), np.zeros(len(faulty)))
    hits = np.flatnonzero(run >= n_monitor)
    return int(hits[0]) if hits.size else -1


def declaration_times(windows: Windows, faulty: np.ndarray, n_monitor: int = 1) -> pd.Series:
    """``t_declare`` per trajectory that has a declaration (index: trajectory_id)."""
    run = faulty_run_lengths(faulty, windows.trajectory_id)
    hit = np.flatnonzero(run >= n_monitor)
    ids, first = np.unique(windows.trajectory_id[hit], return_index=True)
    return pd.Series(windows.t_end[hit[first]], index=pd.Index(ids, name="trajectory_id"), name="t_declare")


def classify_outcomes(table: pd.DataFrame) -> np.ndarray:
    """Outcome of each row of a table with ``fault_type, fell, onset, t_fall, t_declare`` (NaN = never)."""
    fell = table["fell"].astype(bool).to_numpy()
    t_dec = table["t_declare"].to_numpy(dtype=float)
    declared = np.isfinite(t_dec)
    abrupt = (table["fault_type"] == "abrupt").to_numpy()
    onset = table["onset"].to_numpy(dtype=float)
    t_fall = table["t_fall"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        in_time = declared & (t_dec < t_fall)
        early = in_time & abrupt & (t_dec < onset)
    return np.select(
        [fell & early, fell & in_time, fell, declared],
        ["early", "TP", "FN", "FP"],
        "TN",
    )


def trajectory_outcomes(
    windows: Windows,
    faulty: np.ndarray,
    trajectories: pd.DataFrame,
    trajectory_ids: Sequence[int] | np.ndarray | None = None,
    *,
    n_monitor: int = 1,
) -> pd.DataFrame:
    """One row per trajectory (``trajectory_id, fault_type, fell, onset, t_fall, t_declare, outcome``).

    ``trajectory_ids`` defaults to those with windows; a listed trajectory without windows
    is never declared (FN if it fell, TN if safe).
    """
    _check_trajectories(trajectories)
    if len(faulty) != len(windows):
        raise DatasetError(f"{len(faulty)} decisions for {len(windows)} windows")
    ids = np.unique(windows.trajectory_id) if trajectory_ids is None else np.asarray(trajectory_ids)
    table = trajectories.set_index("trajectory_id").reindex(ids)
    if table["fell"].isna().any():
        raise DatasetError("trajectory ids not in the trajectories table")
    table = table.reset_index()[["trajectory_id", "fault_type", "fell", "onset", "t_fall"]]
    table["fell"] = table["fell"].astype(bool)
    t_dec = declaration_times(windows, faulty, n_monitor)
    table["t_declare"] = t_dec.reindex(table["trajectory_id"]).to_numpy(dtype=float)
    table["outcome"] = classify_outcomes(table)
    return table


def outcome_metrics(outcomes: pd.DataFrame) -> dict[str, float | int]:
    """Counts and rates of an outcomes table (see module doc for the definitions)."""
    counts = outcomes["outcome"].value_counts()
    n = {k: int(counts.get(k, 0)) for k in OUTCOMES}
    n_fall = n["TP"] + n["FN"] + n["early"]
    n_safe = n["FP"] + n["TN"]
    tp = outcomes[outcomes["outcome"] == "TP"]
    lead = (tp["t_fall"] - tp["t_declare"]).to_numpy(dtype=float)
    return {
        "n_fall": n_fall,
        "n_safe": n_safe,
        "n_tp": n["TP"],
        "n_fn": n["FN"],
        "n_early": n["early"],
        "n_fp": n["FP"],
        "n_tn": n["TN"],
        "fpr": n["FP"] / n_safe if n_safe else float("nan"),
        "fnr": (n["FN"] + n["early"]) / n_fall if n_fall else float("nan"),
        "early_alarm_rate": n["early"] / n_fall if n_fall else float("nan"),
        "mean_lead_time": float(lead.mean()) if lead.size else float("nan"),
    }


def _meets(metrics: dict[str, Any], max_fpr: float, max_fnr: float) -> bool:
    """Both bounds hold (a rate that is NaN for lack of trajectories does not violate its bound)."""
    return not (metrics["fpr"] > max_fpr + 1e-12) and not (metrics["fnr"] > max_fnr + 1e-12)


# ----------------------------------------------------------------------------- splits
@dataclass(frozen=True)
class FoldSplit:
    """Trajectory ids of one fold's train / validation / test sets."""

    fold: int
    train: np.ndarray
    val: np.ndarray
    test: np.ndarray


def stratification_key(trajectories: pd.DataFrame) -> np.ndarray:
    """Outcome (fell), combined with the fault type when the data set mixes fault types."""
    key = trajectories["fell"].astype(bool).map({True: "fall", False: "safe"}).astype(str)
    if trajectories["fault_type"].nunique() > 1:
        key = trajectories["fault_type"].astype(str) + "_" + key
    return key.to_numpy()


def split_folds(
    trajectories: pd.DataFrame, n_folds: int = 5, *, val_fraction: float = 0.25, seed: int = 0
) -> list[FoldSplit]:
    """Stratified K folds over trajectories; each fold's rest is split train/val (stratified, seeded)."""
    ids = trajectories["trajectory_id"].to_numpy()
    key = stratification_key(trajectories)
    skf = StratifiedKFold(n_splits=n_folds, shuffle=True, random_state=seed)
    folds = []
    for k, (rest, test) in enumerate(skf.split(ids, key)):
        train, val = train_test_split(
            ids[rest], test_size=val_fraction, stratify=key[rest], random_state=seed + 1000 * (k + 1)
        )
        folds.append(FoldSplit(fold=k + 1, train=np.sort(train), val=np.sort(val), test=np.sort(ids[test])))
    return folds


# ----------------------------------------------------------------------------- training and TLT search
DetectorFactory = Callable[[], Any]


def _new_detector(make_detector: Any) -> Any:
    """A fresh unfitted detector from an estimator (cloned) or a zero-argument factory."""
    if hasattr(make_detector, "get_params"):
        return clone(make_detector)
    return make_detector()


def faulty_from_decision(decision: np.ndarray) -> np.ndarray:
    """Faulty windows: decision value <= 0 (predict's convention for both detectors)."""
    return np.asarray(decision) <= 0


def prepare_windows(features_df: pd.DataFrame, trajectories: pd.DataFrame, cfg: EvalConfig) -> Windows:
    """Select samples (transient cut, safe 6 s, incipient from onset, before the fall) and window them."""
    kept = select_samples(
        features_df,
        trajectories,
        t_transient=cfg.t_transient,
        safe_duration=cfg.safe_duration,
        incipient_from_onset=cfg.incipient_from_onset,
    )
    return make_windows(kept, cfg.features, cfg.n_window, on_short=cfg.on_short)


@dataclass
class _Trial:
    tlt: float
    metrics: dict[str, Any]
    feasible: bool
    fit_s: float = 0.0  # wall time of this trial's fit (0 when its labels repeat an earlier trial's)
    score_s: float = 0.0  # wall time of scoring train + validation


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

    A TLT whose labels hold a single class cannot train a detector and is infeasible.
    If no TLT is feasible, the one minimising fpr + fnr is taken (largest on ties) and
    ``feasible`` is False.
    """
    grid = cfg.tlt_grid()
    info = trajectory_arrays(train.trajectory_id, trajectories)
    trials: dict[int, _Trial] = {}
    by_labels: dict[bytes, _Trial] = {}

    kept: dict[int, Any] = {}  # the model of the highest feasible TLT so far (at most one entry)

    def run(i: int) -> _Trial:
        if i in trials:
            return trials[i]
        y = window_labels(train, trajectories, float(grid[i]), info=info)
        key = y.tobytes()
        model = None
        if key in by_labels:  # same labels as another TLT: same detector, same result
            prev = by_labels[key]
            trial = _Trial(float(grid[i]), prev.metrics, prev.feasible)
        elif np.unique(y).size < 2:
            nan = float("nan")
            metrics = {"fpr": nan, "fnr": nan, "mean_lead_time": nan, "n_train_faulty": int((y == FAULTY).sum())}
            trial = _Trial(float(grid[i]), metrics, False)
        else:
            start = time.perf_counter()
            model = _new_detector(make_detector).fit(train.X, y)
            fitted = time.perf_counter()
            faulty = faulty_from_decision(model.decision_function(evaluation.X))
            outcomes = trajectory_outcomes(evaluation, faulty, trajectories, eval_ids, n_monitor=cfg.n_monitor)
            metrics = outcome_metrics(outcomes) | {"n_train_faulty": int((y == FAULTY).sum())}
            trial = _Trial(
                float(grid[i]),
                metrics,
                _meets(metrics, cfg.max_fpr, cfg.max_fnr),
                fit_s=fitted - start,
                score_s=time.perf_counter() - fitted,
            )
        by_labels.setdefault(key, trial)
        trials[i] = trial
        if trial.feasible and model is not None and all(i > j for j in kept):
            kept.clear()
            kept[i] = model
        return trial

    top = len(grid) - 1
    best: int | None = None
    if cfg.search == "grid":
        for i in range(top + 1):
            if run(i).feasible:
                best = i
    elif cfg.search == "top_down":
        for i in range(top, -1, -1):
            if run(i).feasible:
                best = i
                break
    else:
        step = max(1, int(cfg.coarse_factor))
        coarse = sorted(set(range(top, -1, -step)) | {0})  # aligned on the top: no near-duplicate there
        for i in reversed(coarse):
            if run(i).feasible:
                best = i
                break
        if best is None:
            for i in range(top, -1, -1):  # nothing feasible on the coarse grid: scan it all
                if run(i).feasible:
                    best = i
                    break
        else:
            # Bisect between the best feasible coarse point and the next (infeasible) one: under the
            # interval assumption, feasibility there is a step from feasible to infeasible.
            lo, hi = best, min((c for c in coarse if c > best), default=best + 1)
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if run(mid).feasible:
                    lo = mid
                else:
                    hi = mid
            best = lo
    feasible = best is not None
    if best is None:
        for i in range(top + 1):
            run(i)

        def badness(i: int) -> tuple[float, float]:
            m = trials[i].metrics
            total = m["fpr"] + m["fnr"]
            return (np.inf if not np.isfinite(total) else total, -grid[i])

        best = min(trials, key=badness)
    model = kept.get(best)
    if model is None:  # fallback choice, or labels shared with another TLT: refit
        y = window_labels(train, trajectories, float(grid[best]), info=info)
        if np.unique(y).size < 2:
            raise ConfigError("no training lead time gives both safe and faulty training windows")
        model = _new_detector(make_detector).fit(train.X, y)
    rows = [
        {"tlt": t.tlt, "feasible": t.feasible} | t.metrics | {"fit_s": t.fit_s, "score_s": t.score_s}
        for _, t in sorted(trials.items())
    ]
    return TLTSearch(tlt=float(grid[best]), feasible=feasible, model=model, table=pd.DataFrame(rows))


# ----------------------------------------------------------------------------- whole evaluation
@dataclass
class Evaluation:
    """Everything :func:`evaluate_detector` produces for one detector."""

    detector: str
    folds: list[dict[str, Any]]
    predictions: pd.DataFrame
    models: dict[int, Any]
    decisions: pd.DataFrame
    tlt_search: pd.DataFrame
    summary: dict[str, Any]
    config: EvalConfig
    #: Per fold wall times (s): ``search_s`` (whole TLT search), ``n_fits`` and ``fit_s`` / ``score_s``
    #: (summed over the search's fits, or the single fit at a fixed TLT), ``test_s`` (scoring the test set).
    timings: list[dict[str, Any]] = field(default_factory=list)

    def __iter__(self):
        """Unpack as ``folds, predictions, models``."""
        return iter((self.folds, self.predictions, self.models))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready ``{"folds": [...], "summary": {...}, "config": {...}}``."""
        return {"folds": self.folds, "summary": self.summary, "config": asdict(self.config)}


def summarize(folds: Sequence[dict[str, Any]], predictions: pd.DataFrame) -> dict[str, Any]:
    """Fold averages of the rates and lead time, plus the lead time pooled over all test TPs."""
    frame = pd.DataFrame(folds)
    tp = predictions[predictions["outcome"] == "TP"]
    lead = (tp["t_fall"] - tp["t_declare"]).to_numpy(dtype=float)
    out: dict[str, Any] = {"n_folds": len(frame)}
    for name in ("training_lead_time", "fpr", "fnr", "early_alarm_rate", "mean_lead_time"):
        out[name] = float(frame[name].mean()) if len(frame) else float("nan")
        out[f"{name}_std"] = float(frame[name].std(ddof=0)) if len(frame) else float("nan")
    out["lead_time_pooled"] = float(lead.mean()) if lead.size else float("nan")
    out["all_feasible"] = bool(frame["tlt_feasible"].all()) if len(frame) else False
    return out


def evaluate_detector(
    name: str,
    make_detector: Any,
    features_df: pd.DataFrame,
    trajectories: pd.DataFrame,
    cfg: EvalConfig | None = None,
    *,
    windows: Windows | None = None,
    folds: Sequence[FoldSplit] | None = None,
    progress: bool = False,
) -> Evaluation:
    """Per fold: choose the TLT on train+val (or use ``cfg.tlt``), then score the test trajectories.

    ``make_detector`` is an unfitted estimator (cloned per fit) or a zero-argument
    factory. ``windows`` / ``folds`` may be passed to share them between detectors.
    The fold's model is the one fitted on the training set at the chosen TLT. Folds run
    in ``cfg.n_jobs`` joblib workers (same results as sequential: every fit is seeded);
    ``progress`` shows a tqdm bar over folds.

    A fixed TLT whose training labels hold a single class (TLT = 0 labels no window
    faulty, see :mod:`falldet.learn.labels`) trains no detector: that fold has no entry in
    ``models``, NaN decision values, never declares (FPR 0, FNR 1) and
    ``tlt_feasible=False``, so a sweep over TLT includes its left end instead of failing.
    """
    cfg = cfg if cfg is not None else EvalConfig()
    _check_trajectories(trajectories)
    windows = windows if windows is not None else prepare_windows(features_df, trajectories, cfg)
    if windows.n_window != cfg.n_window or windows.feature_names != cfg.features:
        raise ConfigError("windows were made with a different n_window or feature list than cfg")
    folds = (
        list(folds)
        if folds is not None
        else split_folds(trajectories, cfg.n_folds, val_fraction=cfg.val_fraction, seed=cfg.seed)
    )
    jobs = (delayed(_evaluate_fold)(name, make_detector, windows, trajectories, split, cfg) for split in folds)
    if cfg.n_jobs == 1 or len(folds) == 1:
        results = (job[0](*job[1], **job[2]) for job in jobs)
    else:
        results = Parallel(n_jobs=cfg.n_jobs, return_as="generator")(jobs)
    fold_rows, predictions, decisions, searches, models, timings = [], [], [], [], {}, []
    for r in tqdm(results, total=len(folds), desc=f"{name} folds", unit="fold", disable=not progress):
        metrics = r["row"]
        fold_rows.append(metrics)
        predictions.append(r["outcomes"])
        decisions.append(r["decisions"])
        if r["search"] is not None:
            searches.append(r["search"])
        if r["model"] is not None:
            models[metrics["fold"]] = r["model"]
        else:
            log.warning("%s fold %d: TLT %.2f s labels one class only; no detector, no declaration",
                        name, metrics["fold"], metrics["training_lead_time"])
        timings.append(r["timing"])
        log.info(
            "%s fold %d: TLT %.2f s, fpr %.3f, fnr %.3f, lead %.3f s (%.1f s)",
            name,
            metrics["fold"],
            metrics["training_lead_time"],
            metrics["fpr"],
            metrics["fnr"],
            metrics["mean_lead_time"],
            r["timing"]["total_s"],
        )
    pred = pd.concat(predictions, ignore_index=True)[list(PREDICTION_COLUMNS)]
    return Evaluation(
        detector=name,
        folds=fold_rows,
        predictions=pred,
        models=models,
        decisions=pd.concat(decisions, ignore_index=True),
        tlt_search=pd.concat(searches, ignore_index=True) if searches else pd.DataFrame(),
        summary=summarize(fold_rows, pred),
        config=cfg,
        timings=timings,
    )


def thin_windows(windows: Windows, stride: int) -> Windows:
    """Every ``stride``-th window of each trajectory, counted back from its last (the one nearest the fall).

    Consecutive windows share ``n_window - 1`` samples, so a detector fitted on the
    thinned set sees nearly the same data at a fraction of the cost (SVC fits grow
    faster than linearly with the number of windows).
    """
    if stride < 1:
        raise ConfigError(f"stride must be >= 1, got {stride}")
    if stride == 1 or len(windows) == 0:
        return windows
    tid = windows.trajectory_id
    last = np.r_[tid[1:] != tid[:-1], True]
    # Position counted from the trajectory's last window: reverse cumulative count within each trajectory.
    end_index = np.flatnonzero(last)
    owner_end = end_index[np.searchsorted(end_index, np.arange(len(tid)))]
    return windows.subset((owner_end - np.arange(len(tid))) % stride == 0)


def _evaluate_fold(
    name: str, make_detector: Any, windows: Windows, trajectories: pd.DataFrame, split: FoldSplit, cfg: EvalConfig
) -> dict[str, Any]:
    """One fold: TLT search (or fixed TLT) and fit on train, then the test outcomes (runs in a worker)."""
    start = time.perf_counter()
    train = thin_windows(windows.for_trajectories(split.train), cfg.train_stride)
    eval_ids = np.concatenate([split.train, split.val])
    search_table = None
    if cfg.tlt is None:
        search = search_training_lead_time(
            make_detector, train, windows.for_trajectories(eval_ids), trajectories, eval_ids, cfg
        )
        tlt, feasible, model = search.tlt, search.feasible, search.model
        search_table = search.table.assign(fold=split.fold)
        timing = {
            "fold": split.fold,
            "search_s": time.perf_counter() - start,
            "n_fits": int((search.table["fit_s"] > 0).sum()),
            "fit_s": float(search.table["fit_s"].sum()),
            "score_s": float(search.table["score_s"].sum()),
        }
    else:
        tlt = float(cfg.tlt)
        y = window_labels(train, trajectories, tlt)
        feasible = np.unique(y).size == 2
        model = _new_detector(make_detector).fit(train.X, y) if feasible else None
        timing = {"fold": split.fold, "search_s": 0.0, "n_fits": int(feasible),
                  "fit_s": time.perf_counter() - start, "score_s": 0.0}
    timing["n_train_windows"] = len(train)
    tested = time.perf_counter()
    test = windows.for_trajectories(split.test)
    decision = model.decision_function(test.X) if model is not None else np.full(len(test), np.nan)
    outcomes = trajectory_outcomes(test, faulty_from_decision(decision), trajectories, split.test,
                                   n_monitor=cfg.n_monitor)
    timing["test_s"] = time.perf_counter() - tested
    timing["total_s"] = time.perf_counter() - start
    metrics = outcome_metrics(outcomes)
    decisions = pd.DataFrame(
        {"detector": name, "fold": split.fold, "trajectory_id": test.trajectory_id, "t_end": test.t_end,
         "decision": decision}
    )
    return {
        "row": {"fold": split.fold, "training_lead_time": tlt, "tlt_feasible": feasible} | metrics,
        "outcomes": outcomes.assign(detector=name, fold=split.fold),
        "decisions": decisions,
        "search": search_table,
        "model": model,
        "timing": timing,
    }


__all__ = [
    "EvalConfig",
    "Evaluation",
    "FoldSplit",
    "SAFE",
    "FAULTY",
    "classify_outcomes",
    "declaration_index",
    "declaration_times",
    "evaluate_detector",
    "faulty_from_decision",
    "faulty_run_lengths",
    "outcome_metrics",
    "prepare_windows",
    "search_training_lead_time",
    "split_folds",
    "stratification_key",
    "summarize",
    "thin_windows",
    "trajectory_outcomes",
]
