"""The detection pipeline: data set -> features -> windows -> detectors -> reports (``+experiment=abrupt|...``).

:func:`start_run` is what every experiment runner starts from (the config checked, the
data set loaded or generated, its features, the folds and the oracle, timed);
:func:`run_experiment` runs the whole chain of Sections II.D-III on it for
``+experiment=abrupt|incipient|both|intermittent|all``; :func:`write_outputs`
(:mod:`falldet.experiments.runs.outputs`) and :func:`finish_run` write what the binary and the
multi-class experiments share. The per-sample features (and raw signals) are those of the run's
chain front (:func:`chain_inputs`, a :class:`~falldet.learn.chain.ChainInputs`), the same code
that runs a saved model on logs and online. The run directory then holds:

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
- ``models/<detector>_fold<k>.skops`` and its model card ``<detector>_fold<k>.card.json``
  (:mod:`falldet.experiments.runs.model_card`; load both as a fitted chain with
  :func:`~falldet.experiments.runs.saved_run.load_saved_run`);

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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from falldet.data.horizon import horizon_warning, unsettled_at_horizon
from falldet.errors import ConfigError, DatasetError
from falldet.experiments.app.artifacts import Timings, write_json
from falldet.experiments.app.config import RunConfig
from falldet.experiments.app.registry import (
    DETECTORS,
    SIGNAL_DETECTORS,
    check_detector_settings,
    input_names,
    make_detector,
)
from falldet.experiments.runs.outputs import summary_lines, write_outputs
from falldet.learn.chain import ChainInputs
from falldet.learn.evaluation import Evaluation, evaluate_detector, prepare_windows
from falldet.learn.features import FEATURES_ALL, feature_relevance
from falldet.learn.features3d import FEATURES_3D
from falldet.learn.metrics.bounds import oracle_lead_times, oracle_summary
from falldet.learn.metrics.ttf import evaluate_ttf, make_cnn_head
from falldet.learn.model_selection.splits import FoldSplit, split_folds
from falldet.learn.scaling import RobotScale
from falldet.learn.windows import Windows
from falldet.logs.kinematics import RobotKinematics
from falldet.robots.whole import WholeBody
from falldet.schema import HUMANOID_MEASURED_COLUMNS, MEASURED_COLUMNS
from falldet.sim.scenario import simulate
from falldet.sim.trajectory import SimulateFn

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
    pool = FEATURES_3D if cfg.robot.whole else FEATURES_ALL
    unknown = [f for f in cfg.features.names if f not in pool]
    if unknown:
        kind = "a whole 3D robot's (robot.model=whole)" if cfg.robot.whole else "the planar robot's"
        raise ConfigError(f"features.names: {unknown} are not among {kind} features {list(pool)}")
    if cfg.features.n_window < 1:
        raise ConfigError(f"features.n_window must be >= 1, got {cfg.features.n_window}")
    if "cnn" in cfg.detectors and cfg.cnn.backend == "jax":
        from falldet.learn.detectors.convnet_jax import require_jax

        require_jax()  # before any data is simulated: a missing extra is one line
    for name in cfg.detectors:
        check_detector_settings(name, cfg)
        if cfg.robot.whole and name not in SIGNAL_DETECTORS and not set(input_names(name, cfg)) <= set(FEATURES_3D):
            raise ConfigError(f"detectors: {name} reads {list(input_names(name, cfg))[:4]}, which a whole 3D robot's "
                              f"runs (robot.model=whole) do not have; its detectors: svm, ward, threshold, "
                              f"capture_point, cnn")


def load_dataset(cfg: RunConfig, config_yaml: str) -> tuple[Path, pd.DataFrame, pd.DataFrame]:
    """``(directory, trajectories, samples)`` of the experiment's fault types, generating the data set if missing."""
    from falldet.data.generate import generate_dataset
    from falldet.data.store import read_dataset

    directory = generate_dataset(cfg.scenario(), cfg.dataset, config_yaml, variability=cfg.variability,
                                 simulate_fn=simulate_function(cfg))
    trajectories, samples = read_dataset(directory)
    keep = trajectories["fault_type"].isin(list(cfg.fault_types))
    trajectories = trajectories[keep].reset_index(drop=True)
    samples = samples[samples["trajectory_id"].isin(trajectories["trajectory_id"])].reset_index(drop=True)
    if trajectories.empty:
        raise DatasetError(f"the data set {directory} has no trajectories of fault types {list(cfg.fault_types)}")
    return directory, trajectories, samples


def simulate_function(cfg: RunConfig) -> SimulateFn:
    """The run's simulate function: falldet's planar simulator, or the whole 3D robot's in MuJoCo
    (``robot.model=whole``)."""
    if not cfg.robot.whole:
        return simulate
    from falldet.mujoco.humanoid.simulate import simulate_humanoid

    return simulate_humanoid


def whole_body(name: str) -> WholeBody:
    """The whole robot ``name``'s body description (feet, soles, IMU, trunk) for its state estimate, from its
    MuJoCo model."""
    from falldet.mujoco.humanoid.sensing import whole_body as body_of
    from falldet.mujoco.humanoid.simulate import standing_humanoid

    return body_of(standing_humanoid(name)[0])


def whole_kinematics(name: str) -> RobotKinematics:
    """The whole robot ``name``'s URDF and soles, for reading its recordings (:mod:`falldet.logs.kinematics`)."""
    return RobotKinematics(whole_body(name))


def robot_scale(cfg: RunConfig) -> RobotScale:
    """The run's robot's scales (standing CoM height at ``controller.q_ref``, mass, gravity) of its nominal model."""
    return RobotScale.standing(cfg.robot.load(), cfg.controller.q_ref)


def chain_inputs(cfg: RunConfig, *, raw: bool = False) -> ChainInputs:
    """The front of the run's fitted chains: ``features.names`` (or, ``raw``, the signals of ``sensors.kind``) of
    the run's robot and sensing, over the robot's scales with ``features.dimensionless`` (features only)."""
    names = input_names("cnn", cfg) if raw else tuple(cfg.features.names)
    scale = robot_scale(cfg) if cfg.features.dimensionless and not raw else None
    return ChainInputs(names, cfg.robot.load(), sensing=cfg.sensors.kind, raw=raw, scale=scale,
                       whole=cfg.robot.whole, body=whole_body(str(cfg.robot.name)) if cfg.robot.whole else None)


def sample_features(cfg: RunConfig, samples: pd.DataFrame, directory: Path,
                    inputs: ChainInputs | None = None) -> pd.DataFrame:
    """The per-sample features of the chain front ``inputs`` (default :func:`chain_inputs`): with
    ``sensors=realistic`` of the state estimate (measured columns only); with ``features.dimensionless`` each
    over its robot's scale (:func:`robot_scale`).

    Labels and outcomes still come from the true trajectories table.
    """
    if cfg.sensors.kind == "realistic":
        measured = HUMANOID_MEASURED_COLUMNS if cfg.robot.whole else MEASURED_COLUMNS
        missing = [c for c in measured if c not in samples.columns]
        if missing:
            raise DatasetError(f"sensors=realistic computes the features from measured signals, but the data set "
                               f"{directory} has no measured columns {missing} (it was made with ideal sensors)")
    return (inputs if inputs is not None else chain_inputs(cfg)).table(samples)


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
    #: the front of the feature detectors' chains (what ``features`` was computed with), and of the raw-signal ones'
    inputs: ChainInputs | None = field(default=None, repr=False)
    signal_inputs: ChainInputs | None = field(default=None, repr=False)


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
    warning = None if cfg.robot.whole else horizon_warning(unsettled_at_horizon(trajectories, samples),
                                                            cfg.dataset.t_final)
    if warning:
        log.warning("data set %s: %s", directory, warning)
    inputs = chain_inputs(cfg)
    signal_inputs = chain_inputs(cfg, raw=True) if SIGNAL_DETECTORS & set(cfg.detectors) else None
    with timings.stage("features"):
        features_df = sample_features(cfg, samples, directory, inputs)
        signals = signal_inputs.table(samples) if signal_inputs is not None else None
    ecfg = cfg.eval
    folds = split_folds(trajectories, ecfg.n_folds, val_fraction=ecfg.val_fraction, seed=ecfg.seed)
    oracle = oracle_summary(oracle_lead_times(features_df, trajectories), folds)
    return Run(cfg, run_dir, started, timings, directory, trajectories, features_df, folds, oracle, signals, inputs,
               signal_inputs)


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
    pool = [f for f in (*FEATURES_ALL, *FEATURES_3D) if f in rows.columns]
    table = feature_relevance(rows, trajectories, list(dict.fromkeys(pool)), t_min=t_min)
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


__all__ = [
    "MAX_RELEVANCE_SAMPLES",
    "Run",
    "chain_inputs",
    "check_config",
    "detector_windows",
    "finish_run",
    "load_dataset",
    "relevance_table",
    "robot_scale",
    "run_experiment",
    "sample_features",
    "start_run",
    "summary_lines",
    "write_outputs",
]
