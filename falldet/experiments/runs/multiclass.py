"""``+experiment=multiclass``: the multi-class detectors of Section IV beside the binary ones, on the same folds.

On abrupt + incipient trajectories, for each family in ``detectors`` (svm, ward): the
binary detector trained on both fault types (``svm``, ``ward``, as ``+experiment=both``)
and, for svm and ward, the composite (``multiclass-svm``, ``multiclass-ward``: identifier + abrupt and
incipient detectors, :mod:`falldet.learn.multiclass`). The run directory holds what
:func:`~falldet.experiments.runs.pipeline.run_experiment` writes (results.json with the same
per-fold entries, so the sweep summary and ``benchmarks/results_tables.py`` read it), plus:

- in results.json, ``identifier``: per fold the window accuracy on the validation
  trajectories and, on the test trajectories, the accuracy and the identification delay
  on abrupt faults (mean and max, s and samples); ``multiclass``: each model's features;
- ``models/multiclass-<family>_fold<k>_{identifier,abrupt,incipient}.skops``.
"""

from __future__ import annotations

import logging
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pandas as pd

from falldet.errors import ConfigError
from falldet.experiments.app.artifacts import save_model, to_jsonable, write_json
from falldet.experiments.app.config import RunConfig
from falldet.experiments.app.registry import SIGNAL_DETECTORS, input_names, make_detector
from falldet.experiments.reports.results import multiclass_markdown
from falldet.experiments.runs.pipeline import Run, finish_run, start_run, write_outputs
from falldet.learn.config import FeatureSelection
from falldet.learn.detectors import WardEffortDetector
from falldet.learn.detectors.multiclass import select_features
from falldet.learn.evaluation import Evaluation, evaluate_detector, prepare_windows
from falldet.learn.features import FEATURES_ALL
from falldet.learn.identifier import FaultTypeIdentifier
from falldet.learn.model_selection.feature_selection import SelectionConfig, select_for_folds
from falldet.learn.model_selection.splits import FoldSplit
from falldet.learn.multiclass import FAULT_TYPES, MulticlassFeatures, MulticlassFoldResult, evaluate_multiclass
from falldet.learn.windows import Windows

log = logging.getLogger(__name__)

#: The detector families that get a multi-class composite (the paper's two); others run binary only.
COMPOSITE_FAMILIES: tuple[str, ...] = ("svm", "ward")


def multiclass_features(cfg: RunConfig) -> MulticlassFeatures:
    """The features of the identifier and of each detector (a detector's default: ``features.names``)."""
    m, default = cfg.multiclass, tuple(cfg.features.names)
    chosen = MulticlassFeatures(
        identifier=tuple(m.identifier_features),
        abrupt=tuple(m.abrupt_features) if m.abrupt_features else default,
        incipient=tuple(m.incipient_features) if m.incipient_features else default,
    )
    for key in ("identifier", "abrupt", "incipient"):
        unknown = [f for f in getattr(chosen, key) if f not in FEATURES_ALL]
        if unknown or not getattr(chosen, key):
            raise ConfigError(f"multiclass.{key}_features: unknown or no features {unknown}")
    return chosen


def selected_features(cfg: RunConfig, features_df: pd.DataFrame, trajectories: pd.DataFrame,
                      folds: list[FoldSplit], default: MulticlassFeatures,
                      dataset_dir: Path) -> dict[int, MulticlassFeatures]:
    """``features=sfs``: each fold's abrupt and incipient features by forward selection (Ward surrogate, cached)."""
    sfs = cfg.features.sfs
    candidates = tuple(sfs.candidates) if sfs.candidates else tuple(f for f in FEATURES_ALL if f in features_df)
    unknown = [f for f in candidates if f not in features_df]
    if unknown:
        raise ConfigError(f"features.sfs.candidates: unknown features {unknown}")
    surrogate = WardEffortDetector(cfg.features.n_window, ridge=cfg.ward.ridge,
                                   max_dcor_samples=cfg.ward.max_dcor_samples, random_state=cfg.eval.seed)
    settings = SelectionConfig(candidates=candidates, n_select=1, training_lead_time=sfs.training_lead_time,
                               n_splits=sfs.n_splits, max_fpr=cfg.eval.max_fpr, max_fnr=cfg.eval.max_fnr)
    chosen = select_for_folds(surrogate, features_df, trajectories, folds,
                              {"abrupt": sfs.n_abrupt, "incipient": sfs.n_incipient}, settings, cfg.eval,
                              n_window=cfg.features.n_window, max_trajectories=sfs.max_trajectories,
                              cache_dir=Path(sfs.cache_dir), dataset=Path(dataset_dir).name)
    for fold, kinds in chosen.items():
        log.info("fold %d selected features: %s", fold, kinds)
    return {fold: MulticlassFeatures(default.identifier, tuple(k["abrupt"]), tuple(k["incipient"]))
            for fold, k in chosen.items()}


def identifier_summary(evaluations: dict[str, Evaluation]) -> dict[str, Any]:
    """Per composite: each fold's identifier figures and, over folds, accuracy and delay (fold means; max of maxima)."""
    out: dict[str, Any] = {}
    for name, ev in evaluations.items():
        folds = [f for f in ev.folds if isinstance(f, MulticlassFoldResult)]
        if not folds:
            continue
        test = pd.DataFrame([f.identifier_test for f in folds])
        val = pd.DataFrame([f.identifier_val for f in folds])
        out[name] = {
            "folds": [{"fold": f.fold, "val": f.identifier_val, "test": f.identifier_test} for f in folds],
            "val_accuracy": float(val["accuracy"].mean()),
            "test_accuracy": float(test["accuracy"].mean()),
            "delay_mean_s": float(test["delay_mean_s"].mean()),
            "delay_max_s": float(test["delay_max_s"].max()),
            "delay_mean_samples": float(test["delay_mean_samples"].mean()),
            "delay_max_samples": int(test["delay_max_samples"].max()),
            "n_abrupt_missed": int(test["n_abrupt_missed"].sum()),
            "n_abrupt_early": int(test["n_abrupt_early"].sum()),
            "n_incipient_switched": int(test["n_incipient_switched"].sum()),
            "n_incipient": int(test["n_incipient"].sum()),
        }
    return out


def fold_features(cfg: RunConfig, run: Run, features: MulticlassFeatures
                  ) -> tuple[MulticlassFeatures, dict[int, MulticlassFeatures]]:
    """The features of every model (their union over folds) and each fold's: ``features`` itself, or with
    ``features=sfs`` each fold's selection (timed as the ``feature_selection`` stage)."""
    if cfg.features.selection != FeatureSelection.sfs:
        return features, {split.fold: features for split in run.folds}
    with run.timings.stage("feature_selection"):
        per_fold = selected_features(cfg, run.features, run.trajectories, run.folds, features, run.dataset_dir)
    union = MulticlassFeatures(features.identifier, *(
        tuple(dict.fromkeys(n for f in per_fold.values() for n in getattr(f, kind))) for kind in FAULT_TYPES))
    return union, per_fold


def evaluate_families(cfg: RunConfig, run: Run, windows: Windows, per_fold: dict[int, MulticlassFeatures]
                      ) -> dict[str, Evaluation]:
    """For each family of ``detectors``: the binary detector (on its inputs: ``features.names``, or a model-based
    rule's feature) and, for svm and ward, its multi-class composite."""
    identifier = FaultTypeIdentifier(cfg.features.n_window, C=cfg.multiclass.identifier_C)
    evaluations: dict[str, Evaluation] = {}
    for family in cfg.detectors:
        with run.timings.stage(f"evaluate_{family}"):
            evaluations[family] = evaluate_detector(family, make_detector(family, cfg),
                                                    select_features(windows, input_names(family, cfg)),
                                                    run.trajectories,
                                                    cfg.eval, folds=run.folds)
        if family not in COMPOSITE_FAMILIES:
            continue  # the one-feature baseline and the model-based rules run as binary detectors only
        name = f"multiclass-{family}"
        with run.timings.stage(f"evaluate_{name}"):
            evaluations[name] = evaluate_multiclass(name, make_detector(family, cfg), identifier, windows,
                                                    run.trajectories, cfg.eval, run.folds, per_fold,
                                                    period=cfg.sim.record_period)
    return evaluations


def write_multiclass_outputs(run: Run, evaluations: dict[str, Evaluation],
                             per_fold: dict[int, MulticlassFeatures]) -> dict[str, Any]:
    """What :func:`~falldet.experiments.runs.pipeline.write_outputs` writes, with the identifier's figures and each
    model's features added to results.json and results.md, and the composites' three models saved."""
    cfg, run_dir = run.cfg, run.run_dir
    results = write_outputs(run, evaluations)
    results["identifier"] = identifier_summary(evaluations)
    results["multiclass"] = {"identifier_C": cfg.multiclass.identifier_C,
                             "selection": str(cfg.features.selection),
                             "features": {fold: asdict(f) for fold, f in per_fold.items()}}
    write_json(results, run_dir / "results.json")
    with (run_dir / "results.md").open("a", encoding="utf-8") as md:
        md.write("\n" + multiclass_markdown(to_jsonable(results)))
    for name, ev in evaluations.items():
        for f in ev.folds:
            if isinstance(f, MulticlassFoldResult) and f.composite is not None:
                for part in ("identifier", "abrupt", "incipient"):
                    save_model(getattr(f.composite, part), run_dir / "models" / f"{name}_fold{f.fold}_{part}.skops")
    return results


def run_multiclass(cfg: RunConfig, run_dir: Path, config_yaml: str) -> dict[str, Any]:
    """Binary and multi-class detectors on the same folds; writes the run directory, returns results.json's dict."""
    raw = sorted(SIGNAL_DETECTORS & set(cfg.detectors))
    if raw:
        raise ConfigError(f"+experiment=multiclass runs feature detectors only; detectors={list(cfg.detectors)} "
                          f"lists the raw-signal detectors {raw}")
    binary_features = tuple(n for family in cfg.detectors for n in input_names(family, cfg))
    features = multiclass_features(cfg)
    run = start_run(cfg, run_dir, config_yaml)
    features, per_fold = fold_features(cfg, run, features)
    pool = tuple(dict.fromkeys(binary_features + features.identifier + features.abrupt + features.incipient))
    with run.timings.stage("windows"):
        windows = prepare_windows(run.features, run.trajectories, cfg.eval, feature_names=pool,
                                  n_window=cfg.features.n_window)
    evaluations = evaluate_families(cfg, run, windows, per_fold)
    with run.timings.stage("write"):
        results = write_multiclass_outputs(run, evaluations, per_fold)
    identifier_lines = [
        f"{name} identifier: test accuracy {s['test_accuracy']:.4f}, delay on abrupt faults "
        f"mean {s['delay_mean_s']:.3f} s ({s['delay_mean_samples']:.2f} samples), "
        f"max {s['delay_max_s']:.3f} s ({s['delay_max_samples']} samples)" for name, s in results["identifier"].items()]
    finish_run(run, evaluations, len(windows), identifier_lines)
    return results


__all__ = [
    "COMPOSITE_FAMILIES",
    "evaluate_families",
    "fold_features",
    "identifier_summary",
    "multiclass_features",
    "run_multiclass",
    "selected_features",
    "write_multiclass_outputs",
]
