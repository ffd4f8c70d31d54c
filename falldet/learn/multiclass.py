"""Per-fold evaluation of the multi-class detector (Section IV), on the folds of the binary pipeline.

Per fold, using the fold's training (and validation) trajectories only:

1. the identifier (:mod:`falldet.learn.identifier`) is fitted on the training windows'
   abrupt / incipient labels and run, latched, over every training trajectory;
2. the windows are routed as the switching rule will route them at run time: the abrupt
   detector trains on all windows of the abrupt trajectories plus the windows of
   incipient ones at or after a (wrong) switch; the incipient detector on all windows of
   the incipient trajectories plus the windows of abrupt ones before the switch (the push
   windows the identifier missed, or the whole trajectory if it never switched);
3. each detector has its own training-lead-time search
   (:func:`~falldet.learn.model_selection.tlt_search.search_training_lead_time`), fitted on its routed
   training windows and scored on its own fault type's train + validation trajectories;
4. the composite (:class:`~falldet.learn.detectors.multiclass.MulticlassDetector`) scores
   the test trajectories.

The result is an :class:`~falldet.learn.evaluation.Evaluation` with the binary pipeline's
per-fold structure; each fold's ``training_lead_time`` is the incipient detector's (its
output is the default one), the two detectors' TLTs and the identifier's figures are extra keys.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from joblib import delayed

from falldet.learn.config import EvalConfig
from falldet.learn.detectors.multiclass import MulticlassDetector, select_features
from falldet.learn.evaluation import Evaluation, FoldResult, FoldTiming, summarize
from falldet.learn.identifier import UNLABELLED, identification_times, identifier_labels, identifier_report, switched
from falldet.learn.metrics.outcomes import faulty_from_decision, outcome_metrics, trajectory_outcomes
from falldet.learn.model_selection.splits import FoldSplit
from falldet.learn.model_selection.tlt_search import TLTSearch, new_detector, search_training_lead_time
from falldet.learn.windows import Windows, thin_windows
from falldet.parallel import run_jobs
from falldet.schema import PREDICTION_COLUMNS, PUSH_FAULT_TYPES

FAULT_TYPES: tuple[str, str] = ("abrupt", "incipient")
#: The data set fault types each detector of the composite is for: intermittent faults (two pushes) with abrupt.
FAULT_FAMILIES: dict[str, tuple[str, ...]] = {"abrupt": PUSH_FAULT_TYPES, "incipient": ("incipient",)}


@dataclass
class MulticlassFeatures:
    """The features each of the three models reads (names from the windows' pool)."""

    identifier: tuple[str, ...]
    abrupt: tuple[str, ...]
    incipient: tuple[str, ...]


@dataclass
class MulticlassFoldResult(FoldResult):
    """A fold of the composite: :class:`FoldResult` plus both detectors' TLTs, the identifier's figures, the models."""

    tlt_abrupt: float = float("nan")
    tlt_incipient: float = float("nan")
    identifier_val: dict[str, Any] = field(default_factory=dict)
    identifier_test: dict[str, Any] = field(default_factory=dict)
    features: MulticlassFeatures | None = None
    composite: MulticlassDetector | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The binary fold entry plus ``training_lead_time_abrupt / _incipient`` and ``identifier``."""
        return super().to_dict() | {
            "training_lead_time_abrupt": self.tlt_abrupt,
            "training_lead_time_incipient": self.tlt_incipient,
            "identifier": {"val": self.identifier_val, "test": self.identifier_test},
            "features": asdict(self.features) if self.features is not None else None,
        }


def fault_type_ids(trajectories: pd.DataFrame, ids: np.ndarray, fault_type: str) -> np.ndarray:
    """The trajectories of ``ids`` of one detector's fault types (``FAULT_FAMILIES``, else that type alone)."""
    kind = trajectories.set_index("trajectory_id")["fault_type"].reindex(ids)
    return np.asarray(ids)[kind.isin(FAULT_FAMILIES.get(fault_type, (fault_type,))).to_numpy()]


def routed(windows: Windows, is_switched: np.ndarray, trajectories: pd.DataFrame) -> dict[str, Windows]:
    """The windows each detector sees under the switching rule (module doc, step 2)."""
    kind = trajectories.set_index("trajectory_id")["fault_type"].reindex(windows.trajectory_id)
    push = kind.isin(FAULT_FAMILIES["abrupt"]).to_numpy()
    return {"abrupt": windows.subset(push | is_switched),
            "incipient": windows.subset(kind.isin(FAULT_FAMILIES["incipient"]).to_numpy() | ~is_switched)}


def fit_identifier(make_identifier: Any, train: Windows, trajectories: pd.DataFrame) -> Any:
    """The identifier fitted on the labelled training windows (UNLABELLED ones dropped)."""
    y = identifier_labels(train, trajectories)
    keep = y != UNLABELLED
    return new_detector(make_identifier).fit(train.X[keep], y[keep])


def evaluate_multiclass(
    name: str,
    make_detector: Any,
    make_identifier: Any,
    windows: Windows,
    trajectories: pd.DataFrame,
    cfg: EvalConfig,
    folds: Sequence[FoldSplit],
    features: MulticlassFeatures | Mapping[int, MulticlassFeatures],
    *,
    period: float,
) -> Evaluation:
    """The composite on every fold (in parallel on the active back end, as the binary pipeline); ``period`` (s) the
    sample period, for the identification delay in samples. ``features`` may differ per fold (by fold number),
    as per-fold feature selection gives them."""
    per_fold = {s.fold: features for s in folds} if isinstance(features, MulticlassFeatures) else features
    jobs = [delayed(_evaluate_fold)(name, make_detector, make_identifier, windows, trajectories, split, cfg,
                                    per_fold[split.fold], period) for split in folds]
    results = list(run_jobs(jobs)) if len(jobs) > 1 else [job[0](*job[1], **job[2]) for job in jobs]
    pred = pd.concat([r.outcomes for r in results], ignore_index=True)
    pred = pred.assign(ttf_at_declare=np.nan)[list(PREDICTION_COLUMNS)]  # filled by learn.ttf_metrics (eval.ttf)
    return Evaluation(detector=name, folds=list(results), predictions=pred, summary=summarize(results, pred),
                      config=cfg, feature_names=windows.feature_names, n_window=windows.n_window)


def _component_searches(make_detector: Any, windows: Windows, train: dict[str, Windows], trajectories: pd.DataFrame,
                        eval_ids: np.ndarray, features: MulticlassFeatures, cfg: EvalConfig) -> dict[str, TLTSearch]:
    """The TLT search of the abrupt and of the incipient detector: each fitted on its routed training windows
    (thinned) with its own features, and checked on the train + validation trajectories of its fault type."""
    searches: dict[str, TLTSearch] = {}
    for kind in FAULT_TYPES:
        own = fault_type_ids(trajectories, eval_ids, kind)
        names = getattr(features, kind)
        searches[kind] = search_training_lead_time(
            make_detector, select_features(thin_windows(train[kind], cfg.train_stride), names),
            select_features(windows.for_trajectories(own), names), trajectories, own, cfg)
    return searches


def _fold_timing(fold: int, tables: list[pd.DataFrame], *, search_s: float, n_train_windows: int, test_s: float,
                 total_s: float) -> FoldTiming:
    """The fold's timing, the fits and their cost summed over the components' search tables."""
    return FoldTiming(fold=fold, search_s=search_s, n_fits=sum(int((t["fit_s"] > 0).sum()) for t in tables),
                      fit_s=float(sum(t["fit_s"].sum() for t in tables)),
                      score_s=float(sum(t["score_s"].sum() for t in tables)), n_train_windows=n_train_windows,
                      test_s=test_s, total_s=total_s)


def _evaluate_fold(
    name: str,
    make_detector: Any,
    make_identifier: Any,
    windows: Windows,
    trajectories: pd.DataFrame,
    split: FoldSplit,
    cfg: EvalConfig,
    features: MulticlassFeatures,
    period: float,
) -> MulticlassFoldResult:
    start = time.perf_counter()
    train_all = windows.for_trajectories(split.train)
    identifier = fit_identifier(make_identifier, select_features(thin_windows(train_all, cfg.train_stride),
                                                                 features.identifier), trajectories)

    def identify(w: Windows) -> tuple[np.ndarray, np.ndarray]:
        decision = identifier.decision_function(select_features(w, features.identifier).X)
        return decision, switched(w, identification_times(w, decision))

    _, train_switched = identify(train_all)
    train = routed(train_all, train_switched, trajectories)
    searches = _component_searches(make_detector, windows, train, trajectories,
                                   np.concatenate([split.train, split.val]), features, cfg)
    composite = MulticlassDetector(identifier, searches["abrupt"].model, searches["incipient"].model,
                                   features.identifier, features.abrupt, features.incipient)
    search_s = time.perf_counter() - start

    tested = time.perf_counter()
    test = windows.for_trajectories(split.test)
    decision = composite.decision_function(test)
    outcomes = trajectory_outcomes(test, faulty_from_decision(decision), trajectories, split.test,
                                   n_monitor=cfg.n_monitor)
    test_s = time.perf_counter() - tested
    val = windows.for_trajectories(split.val)
    tables = [s.table.assign(fold=split.fold, component=k) for k, s in searches.items()]
    timing = _fold_timing(split.fold, tables, search_s=search_s, n_train_windows=len(train_all), test_s=test_s,
                          total_s=time.perf_counter() - start)
    return MulticlassFoldResult(
        fold=split.fold,
        training_lead_time=searches["incipient"].tlt,
        tlt_feasible=searches["abrupt"].feasible and searches["incipient"].feasible,
        metrics=outcome_metrics(outcomes),
        outcomes=outcomes.assign(detector=name, fold=split.fold),
        decisions=pd.DataFrame({"detector": name, "fold": split.fold, "trajectory_id": test.trajectory_id,
                                "t_end": test.t_end, "decision": decision}),
        search=pd.concat(tables, ignore_index=True),
        model=None,  # three models: see ``composite`` (run-directory models are saved per component)
        timing=timing,
        tlt_abrupt=searches["abrupt"].tlt,
        tlt_incipient=searches["incipient"].tlt,
        identifier_val=identifier_report(val, identify(val)[0], trajectories, period),
        identifier_test=identifier_report(test, identify(test)[0], trajectories, period),
        features=features,
        composite=composite,
    )


__all__ = ["MulticlassFeatures", "MulticlassFoldResult", "evaluate_multiclass", "fault_type_ids", "routed"]
