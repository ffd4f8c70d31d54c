"""The detection pipeline: data set -> features -> windows -> detectors -> reports (``+experiment=abrupt|...``).

:func:`start_run` is what every experiment runner starts from (the config checked, the
data set loaded or generated, its features, the folds and the oracle, timed);
:func:`run_experiment` runs the whole chain of Sections II.D-III on it for
``+experiment=abrupt|incipient|both|intermittent|all``; :func:`write_outputs` and
:func:`finish_run` write what the binary and the multi-class experiments share. The run
directory then holds:

- ``results.json``: ``{"experiment", "dataset", "fault_types", "n_trajectories",
  "detectors": {name: {"folds": [...], "summary": {...}, "config": {...}}}}``, strict JSON
  (NaN and infinities become ``null``);
- ``results.md``: the paper's Tables I-II layout with the paper's numbers beside ours;
- ``predictions.parquet``: one row per detector, fold and test trajectory (the columns of
  :data:`falldet.schema.PREDICTION_COLUMNS`), from which every figure of the tables
  can be recomputed; ``decisions.parquet``: the decision value of every test window;
- ``tlt_search.csv``: every training lead time tried per detector and fold;
- ``feature_relevance.csv``: distance correlation of every candidate feature with the
  remaining lead time (falling trajectories, after the transient);
- ``decisions_<detector>.png`` (the paper's Fig. 2) and ``lead_time_histogram.png``;
- ``models/<detector>_fold<k>.skops`` (load with :func:`~falldet.experiments.app.artifacts.load_model`);

A raw-signal detector (``detectors=[..., cnn]``, :data:`~falldet.experiments.app.registry.SIGNAL_DETECTORS`)
gets windows of the samples' raw signals (:mod:`falldet.learn.signals`) on the same rows, folds and
selection as the feature windows of the others (:func:`detector_windows`).
- ``timings.json``: wall time of each stage and, per detector and fold, of the TLT search
  (fits and scoring) and the test evaluation;
- with ``eval.ttf=true`` (:mod:`falldet.experiments.reports.ttf`): ``results.json["ttf"][detector]``
  (errors of the predicted time to fall at the declarations and after them), ``ttf_at_declare``
  in predictions.parquet, ``ttf_windows.parquet``, ``ttf_<detector>.png``, ``models/ttf_fold<k>.skops``
  and a "Time to fall" section in results.md; with ``detectors=[..., cnn]`` (and ``ttf.cnn_head``, on by
  default) also the CNN time-to-fall head on the raw-signal windows: ``results.json["ttf_cnn_head"][detector]``,
  ``ttf_cnn_windows.parquet``, ``models/ttf_cnn_fold<k>.skops`` and its comparison with the trees in results.md.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from falldet.data.horizon import horizon_warning, unsettled_at_horizon
from falldet.errors import ConfigError, DatasetError
from falldet.experiments.app.artifacts import Timings, save_model, write_json
from falldet.experiments.app.config import RunConfig
from falldet.experiments.app.registry import (
    BASELINE,
    DETECTORS,
    SIGNAL_DETECTORS,
    input_names,
    make_detector,
    validate_detector,
)
from falldet.experiments.reports.results import plot_decisions, plot_lead_time_histogram, write_results_md
from falldet.learn.estimation import estimate_states
from falldet.learn.evaluation import Evaluation, evaluate_detector, prepare_windows
from falldet.learn.features import FEATURES_ALL, compute_features, feature_relevance
from falldet.learn.metrics.bounds import beats, oracle_lead_times, oracle_summary
from falldet.learn.metrics.ttf import TTFRun, evaluate_ttf, make_cnn_head
from falldet.learn.model_selection.splits import FoldSplit, split_folds
from falldet.learn.scaling import RobotScale, dimensionless
from falldet.learn.signals import raw_signals
from falldet.learn.windows import Windows
from falldet.schema import MEASURED_COLUMNS

log = logging.getLogger(__name__)

#: dcor of the relevance table on at most this many samples (seeded subsample): O(n log n) per feature.
MAX_RELEVANCE_SAMPLES = 20_000


# ----------------------------------------------------------------------------- the start of every run
def check_config(cfg: RunConfig) -> None:
    """Clear errors for settings the experiment cannot run with (before any expensive work)."""
    unknown = [d for d in cfg.detectors if d not in DETECTORS]
    if unknown or not cfg.detectors:
        raise ConfigError(f"detectors must be a non-empty list of {list(DETECTORS)}, got {list(cfg.detectors)}")
    if len(set(cfg.detectors)) != len(cfg.detectors):
        raise ConfigError(f"detectors lists a detector twice: {list(cfg.detectors)}")
    bad = [f for f in cfg.fault_types if f not in cfg.dataset.fault_types]
    if bad or not cfg.fault_types:
        raise ConfigError(f"fault_types {list(cfg.fault_types)} must be a non-empty subset of dataset.fault_types "
                         f"{[str(f) for f in cfg.dataset.fault_types]}")
    unknown = [f for f in cfg.features.names if f not in FEATURES_ALL]
    if unknown:
        raise ConfigError(f"features.names: unknown features {unknown}")
    if cfg.features.n_window < 1:
        raise ConfigError(f"features.n_window must be >= 1, got {cfg.features.n_window}")
    for name in cfg.detectors:
        validate_detector(name, cfg)


def load_dataset(cfg: RunConfig, config_yaml: str) -> tuple[Path, pd.DataFrame, pd.DataFrame]:
    """``(directory, trajectories, samples)`` of the experiment's fault types, generating the data set if missing."""
    from falldet.data.generate import generate_dataset
    from falldet.data.store import read_dataset

    directory = generate_dataset(cfg.scenario(), cfg.dataset, config_yaml, variability=cfg.variability)
    trajectories, samples = read_dataset(directory)
    keep = trajectories["fault_type"].isin(list(cfg.fault_types))
    trajectories = trajectories[keep].reset_index(drop=True)
    samples = samples[samples["trajectory_id"].isin(trajectories["trajectory_id"])].reset_index(drop=True)
    if trajectories.empty:
        raise DatasetError(f"the data set {directory} has no trajectories of fault types {list(cfg.fault_types)}")
    return directory, trajectories, samples


def robot_scale(cfg: RunConfig) -> RobotScale:
    """The run's robot's scales (standing CoM height at ``controller.q_ref``, mass, gravity) of its nominal model."""
    return RobotScale.standing(cfg.robot.load(), cfg.controller.q_ref)


def sample_features(cfg: RunConfig, samples: pd.DataFrame, directory: Path) -> pd.DataFrame:
    """The per-sample features; with ``sensors=realistic`` of the state estimate (measured columns only); with
    ``features.dimensionless`` each over its robot's scale (:func:`robot_scale`).

    Labels and outcomes still come from the true trajectories table.
    """
    robot = cfg.robot.load()
    if cfg.sensors.kind == "realistic":
        missing = [c for c in MEASURED_COLUMNS if c not in samples.columns]
        if missing:
            raise DatasetError(f"sensors=realistic computes the features from measured signals, but the data set "
                               f"{directory} has no measured columns {missing} (it was made with ideal sensors)")
        samples = estimate_states(samples, robot)
    features_df = compute_features(samples, robot)
    return dimensionless(features_df, robot_scale(cfg)) if cfg.features.dimensionless else features_df


@dataclass
class Run:
    """What every experiment starts from: its config and directory, the stage timings, and the prepared data."""

    cfg: RunConfig
    run_dir: Path
    started: float  # time.perf_counter() at the start (timings.json's total)
    timings: Timings
    dataset_dir: Path
    trajectories: pd.DataFrame = field(repr=False)
    features: pd.DataFrame = field(repr=False)  # per sample, of the trajectories of cfg.fault_types
    folds: list[FoldSplit] = field(repr=False)
    oracle: dict[str, Any] = field(repr=False)  # oracle_summary over the folds
    #: per sample, the raw signals of cfg.sensors.kind (falldet.learn.signals), when a detector reads them
    signals: pd.DataFrame | None = field(default=None, repr=False)


def start_run(cfg: RunConfig, run_dir: Path, config_yaml: str) -> Run:
    """Check the config, make the run directory, load (or generate) the data set, compute its features, split
    the folds and the oracle on them; timed as the ``dataset`` and ``features`` stages."""
    started = time.perf_counter()
    check_config(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    timings = Timings()
    with timings.stage("dataset"):
        directory, trajectories, samples = load_dataset(cfg, config_yaml)
    counts = trajectories.groupby("fault_type")["fell"].agg(["size", "sum"])
    log.info("data set %s: %s", directory, {k: f"{r['sum']}/{r['size']} fell" for k, r in counts.iterrows()})
    warning = horizon_warning(unsettled_at_horizon(trajectories, samples), cfg.dataset.t_final)
    if warning:
        log.warning("data set %s: %s", directory, warning)
    with timings.stage("features"):
        features_df = sample_features(cfg, samples, directory)
        signals = raw_signals(samples, cfg.sensors.kind) if SIGNAL_DETECTORS & set(cfg.detectors) else None
    ecfg = cfg.eval
    folds = split_folds(trajectories, ecfg.n_folds, val_fraction=ecfg.val_fraction, seed=ecfg.seed)
    oracle = oracle_summary(oracle_lead_times(features_df, trajectories), folds)
    return Run(cfg, run_dir, started, timings, directory, trajectories, features_df, folds, oracle, signals)


def finish_run(run: Run, evaluations: dict[str, Evaluation], n_windows: int, extra_lines: Sequence[str] = ()) -> None:
    """timings.json (each stage, each detector's folds, the total) and the summary printed, then the run dir."""
    stages = run.timings.stages
    stages["total"] = time.perf_counter() - run.started
    detectors = {name: {"total_s": stages[f"evaluate_{name}"], "folds": [t.to_dict() for t in ev.timings]}
                 for name, ev in evaluations.items()}
    write_json({"stages": stages, "detectors": detectors, "n_windows": n_windows,
                "n_trajectories": len(run.trajectories)}, run.run_dir / "timings.json")
    for line in [*summary_lines(evaluations, run.oracle), *extra_lines]:
        print(line)
    print(f"run dir: {run.run_dir.resolve()}")


# ----------------------------------------------------------------------------- the binary experiment
def relevance_table(
    features_df: pd.DataFrame,
    trajectories: pd.DataFrame,
    *,
    t_min: float,
    selected: tuple[str, ...] = (),
    max_samples: int = MAX_RELEVANCE_SAMPLES,
    seed: int = 0,
) -> pd.DataFrame:
    """dcor of every candidate feature with the remaining lead time, on a seeded subsample of the falling samples.

    Columns ``feature, dcor, in_detectors`` (the feature is in ``selected``), ``n_samples``
    (used) and ``n_samples_total`` (falling samples after ``t_min``).
    """
    falls = trajectories.loc[trajectories["fell"].astype(bool), "trajectory_id"]
    rows = features_df[features_df["trajectory_id"].isin(falls) & (features_df["t"] >= t_min)]
    n_total = len(rows)
    if n_total > max_samples:
        rng = np.random.default_rng(seed)
        rows = rows.iloc[np.sort(rng.choice(n_total, max_samples, replace=False))]
    table = feature_relevance(rows, trajectories, [f for f in FEATURES_ALL if f in rows.columns], t_min=t_min)
    return table.assign(in_detectors=table["feature"].isin(selected), n_samples=len(rows), n_samples_total=n_total)


def detector_windows(run: Run) -> dict[str, Windows]:
    """The windows of each detector of the run: of ``features.names``, or of the raw signals for
    :data:`SIGNAL_DETECTORS`; both made once, by the same sample selection (same rows and window ends)."""
    cfg = run.cfg
    made: dict[tuple[str, ...], Windows] = {}
    out: dict[str, Windows] = {}
    for name in cfg.detectors:
        names = input_names(name, cfg)
        if names not in made:
            table = run.signals if name in SIGNAL_DETECTORS else run.features
            made[names] = prepare_windows(table, run.trajectories, cfg.eval, feature_names=names,
                                          n_window=cfg.features.n_window)
            log.info("%d windows of %d samples x %d columns", len(made[names]), made[names].n_window,
                     made[names].n_features)
        out[name] = made[names]
    return out


def feature_windows(run: Run, windows: dict[str, Windows]) -> Windows:
    """The windows of ``features.names`` (what the time-to-fall regressor reads): a feature detector's, or made
    by the same sample selection when every detector of the run reads raw signals."""
    for name, made in windows.items():
        if name not in SIGNAL_DETECTORS:
            return made
    return prepare_windows(run.features, run.trajectories, run.cfg.eval, feature_names=tuple(run.cfg.features.names),
                           n_window=run.cfg.features.n_window)


def run_experiment(cfg: RunConfig, run_dir: Path, config_yaml: str) -> dict[str, Any]:
    """Run one experiment (``cfg.job``) and write its results into ``run_dir``; returns the results dict."""
    run = start_run(cfg, run_dir, config_yaml)
    ecfg, features, timings = cfg.eval, tuple(cfg.features.names), run.timings
    with timings.stage("relevance"):
        relevance = relevance_table(run.features, run.trajectories, t_min=ecfg.t_transient, selected=features,
                                    seed=ecfg.seed)
        relevance.to_csv(run.run_dir / "feature_relevance.csv", index=False)
    with timings.stage("windows"):
        windows = detector_windows(run)

    evaluations: dict[str, Evaluation] = {}
    for name in tqdm(list(cfg.detectors), desc="detectors", unit="detector"):
        log.info("evaluating %s on %d folds", name, len(run.folds))
        with timings.stage(f"evaluate_{name}"):
            evaluations[name] = evaluate_detector(
                name, make_detector(name, cfg), windows[name], run.trajectories, ecfg, folds=run.folds, progress=True
            )
    ttf = cnn_head = None
    if ecfg.ttf:
        with timings.stage("ttf"):
            ttf = evaluate_ttf(feature_windows(run, windows), run.trajectories, run.folds, cfg.ttf, ecfg.seed)
        if cfg.ttf.cnn_head and "cnn" in windows:
            with timings.stage("ttf_cnn_head"):
                cnn_head = evaluate_ttf(windows["cnn"], run.trajectories, run.folds, cfg.ttf, ecfg.seed,
                                        regressor=make_cnn_head(cfg.cnn, cfg.features.n_window, ecfg.seed))
    with timings.stage("write"):
        results = write_outputs(run, evaluations, ttf, cnn_head)
    finish_run(run, evaluations, len(next(iter(windows.values()))))
    return results


# ----------------------------------------------------------------------------- outputs
def results_dict(run: Run, evaluations: dict[str, Evaluation]) -> dict[str, Any]:
    """results.json's content: the experiment, its data, each detector's folds and summary, the bounds."""
    cfg, trajectories = run.cfg, run.trajectories
    results = {
        "experiment": cfg.job,
        "dataset": str(Path(run.dataset_dir).resolve()),
        "fault_types": list(cfg.fault_types),
        "n_trajectories": int(len(trajectories)),
        "n_fell": int(trajectories["fell"].sum()),
        "detectors": {name: ev.to_dict() for name, ev in evaluations.items()},
        "oracle": honest_bounds(evaluations, run.oracle),
        "svm": asdict(cfg.svm),
        "ward": asdict(cfg.ward),
        "threshold": asdict(cfg.threshold),
    }
    if "cnn" in evaluations:
        results["cnn"] = asdict(cfg.cnn)
    if BASELINE in evaluations:
        baseline = evaluations[BASELINE].summary.to_dict()
        results["baseline"] = {"detector": BASELINE, "beaten_by": {
            name: beats(ev.summary.to_dict(), baseline) for name, ev in evaluations.items() if name != BASELINE}}
    return results


def write_tables(run_dir: Path, evaluations: dict[str, Evaluation]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """predictions.parquet, decisions.parquet and tlt_search.csv (when a TLT was searched); returns the first two."""
    predictions = pd.concat([ev.predictions for ev in evaluations.values()], ignore_index=True)
    predictions.to_parquet(run_dir / "predictions.parquet", index=False)
    decisions = pd.concat([ev.decisions for ev in evaluations.values()], ignore_index=True)
    decisions.to_parquet(run_dir / "decisions.parquet", index=False)
    searches = [ev.tlt_search.assign(detector=name) for name, ev in evaluations.items() if not ev.tlt_search.empty]
    if searches:
        pd.concat(searches, ignore_index=True).to_csv(run_dir / "tlt_search.csv", index=False)
    return predictions, decisions


def results_notes(cfg: RunConfig, dataset_dir: Path, trajectories: pd.DataFrame) -> str:
    """The paragraph under results.md's title: the data, the folds and how the training lead time was set."""
    e, tlt = cfg.eval, cfg.eval.training_lead_time
    return (
        f"Experiment `{cfg.job}`: fault types {list(cfg.fault_types)}, {len(trajectories)} trajectories "
        f"({int(trajectories['fell'].sum())} fell), {e.n_folds} folds, "
        + (f"training lead time fixed at {tlt} s." if tlt is not None else
           f"training lead time searched on [0, {e.tlt_max}] s in steps of {e.tlt_step} s "
           f"({e.search}), bounds FPR <= {e.max_fpr}, FNR <= {e.max_fnr}.")
        + f"\n\nData set: `{Path(dataset_dir).resolve()}`."
    )


def write_outputs(run: Run, evaluations: dict[str, Evaluation], ttf: TTFRun | None = None,
                  cnn_head: TTFRun | None = None) -> dict[str, Any]:
    """results.json, results.md, predictions / decisions / TLT-search tables, figures and models (and, given
    ``ttf``, the time-to-fall outputs; given ``cnn_head`` too, the CNN time-to-fall head's)."""
    from falldet.experiments.reports.ttf import attach_all, write_cnn_head, write_ttf

    cfg, run_dir = run.cfg, run.run_dir
    results = results_dict(run, evaluations)
    ttf_section = ""
    if ttf is not None:
        attach_all(evaluations, ttf)
        results["ttf"], ttf_section = write_ttf(run_dir, evaluations, ttf)
        results["ttf_regressor"] = asdict(cfg.ttf) | {
            "fit_s": [f.fit_s for f in ttf.folds], "n_train_windows": [f.n_train for f in ttf.folds]}
        if cnn_head is not None:
            results["ttf_cnn_head"], head_section = write_cnn_head(run_dir, evaluations, cnn_head, results["ttf"])
            results["ttf_cnn_head_regressor"] = asdict(cfg.cnn) | {
                "fit_s": [f.fit_s for f in cnn_head.folds], "n_train_windows": [f.n_train for f in cnn_head.folds]}
            ttf_section += "\n" + head_section
    write_json(results, run_dir / "results.json")
    predictions, decisions = write_tables(run_dir, evaluations)
    figures = [plot_decisions(decisions, predictions, run_dir / f"decisions_{name}.png", detector=name,
                              seed=cfg.eval.seed).name for name in evaluations]
    figures.append(plot_lead_time_histogram(predictions, run_dir / "lead_time_histogram.png").name)
    for name, ev in evaluations.items():
        for fold, model in ev.models.items():
            save_model(model, run_dir / "models" / f"{name}_fold{fold}.skops")
    write_results_md(
        run_dir / "results.md",
        {cfg.job: {name: [f.to_dict() for f in ev.folds] for name, ev in evaluations.items()}},
        title=f"Fall prediction results: {cfg.job}",
        notes=results_notes(cfg, run.dataset_dir, run.trajectories),
        figures=figures,
        bounds=results,
    )
    if ttf_section:
        with open(run_dir / "results.md", "a", encoding="utf-8") as md:
            md.write("\n" + ttf_section)
    return results


def honest_bounds(evaluations: dict[str, Evaluation], oracle: dict[str, Any]) -> dict[str, Any]:
    """The oracle summary with each detector's mean lead as a fraction of the oracle's (fold means)."""
    bound = oracle["mean_lead_time"]
    fraction = {name: ev.summary.mean_lead_time / bound if bound > 0 else float("nan")
                for name, ev in evaluations.items()}
    return oracle | {"lead_fraction": fraction}


def summary_lines(evaluations: dict[str, Evaluation], oracle: dict[str, Any]) -> list[str]:
    """One line per detector (fold-mean FPR, FNR, early-alarm rate, lead time, its fraction of the oracle's, TLT),
    then the oracle's lead time."""
    bound = oracle["mean_lead_time"]
    width = max([10] + [len(name) + 1 for name in evaluations])
    lines = [f"{'detector':<{width}}{'FPR':>8}{'FNR':>8}{'early':>8}{'lead (s)':>10}{'/oracle':>9}{'TLT (s)':>9}"
             "  feasible"]
    for name, ev in evaluations.items():
        s = ev.summary
        lines.append(
            f"{name:<{width}}{s.fpr:>8.3f}{s.fnr:>8.3f}{s.early_alarm_rate:>8.3f}{s.mean_lead_time:>10.3f}"
            f"{s.mean_lead_time / bound:>9.2f}{s.training_lead_time:>9.2f}  {'yes' if s.all_feasible else 'no'}"
        )
    lines.append(f"{'oracle':<{width}}{'':>24}{bound:>10.3f}{1.0:>9.2f}   (first sample at or after the onset)")
    return lines


__all__ = [
    "MAX_RELEVANCE_SAMPLES",
    "Run",
    "check_config",
    "detector_windows",
    "finish_run",
    "honest_bounds",
    "load_dataset",
    "relevance_table",
    "results_dict",
    "results_notes",
    "robot_scale",
    "run_experiment",
    "sample_features",
    "start_run",
    "summary_lines",
    "write_outputs",
    "write_tables",
]
