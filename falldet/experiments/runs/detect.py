"""``+experiment=detect``: a saved detector run on logs (docs/logs.md); declarations out, and a score with outcomes.

``detect.logs=PATH`` (a log table or a folder of them, :mod:`falldet.logs.tables`; or ROS 2 bags read through the
topic map ``ros=NAME``, :mod:`falldet.logs.ros.bags`),
``detect.model=RUN_DIR`` (a finished training run, :mod:`falldet.experiments.runs.saved_run`),
``detect.detector``, ``detect.fold``. The chain is the training run's own: every check of
the logs first (nothing is written for a bad log), then each trajectory held at the
model's sample instants (:mod:`falldet.logs.resample`), the state estimate for a model
trained with ``sensors=realistic``, the features, the selection's first sample (the
transient cut; an incipient fault's onset when the outcomes say so and ``detect.from_onset``),
sliding windows, the model's decision values and the latched declaration
(:mod:`falldet.learn.metrics.outcomes`). Windows end at a sample and hold only earlier ones, so
scoring them at once gives the decisions a detector streaming the samples gives (the
online :class:`~falldet.sim.blocks.detector.FallDetector` block, tested equal).

The run directory gets ``declarations.parquet`` (:data:`~falldet.schema.DECLARATION_COLUMNS`)
and ``results.json``; with outcomes also ``predictions.parquet`` (the run's
:data:`~falldet.schema.PREDICTION_COLUMNS`) and, in results.json, the rates, the lead and the
oracle, from :func:`~falldet.learn.metrics.outcomes.outcome_metrics` and
:func:`~falldet.learn.metrics.bounds.oracle_lead_times`. Each file is written whole or not at all.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from falldet.data.store import write_table_atomic, write_text_atomic
from falldet.errors import ConfigError, DatasetError
from falldet.experiments.app.artifacts import Timings, to_jsonable
from falldet.experiments.app.config import RunConfig
from falldet.experiments.runs.online import first_sample_time
from falldet.experiments.runs.saved_run import SavedRun, load_saved_run
from falldet.learn.detectors.multiclass import MulticlassDetector
from falldet.learn.features import compute_features
from falldet.learn.metrics.bounds import oracle_lead_times
from falldet.learn.metrics.outcomes import (
    classify_outcomes,
    declaration_times,
    faulty_from_decision,
    faulty_run_lengths,
    outcome_metrics,
)
from falldet.learn.windows import Windows, make_windows
from falldet.logs.resample import model_samples
from falldet.logs.ros.discover import bag_paths
from falldet.logs.tables import LogSet, check_logs, read_logs
from falldet.schema import DECLARATION_COLUMNS, LOG_OPTIONAL_MEASURED_COLUMNS, PREDICTION_COLUMNS

log = logging.getLogger(__name__)


def check_robot(saved: SavedRun, logs: LogSet, robot: str) -> str:
    """The robot the logs are of (their ``robot`` column, else ``detect.robot``, else the run's): the run's own."""
    if logs.robot is not None and robot and logs.robot != robot:
        raise ConfigError(f"detect.robot={robot}, but the logs say they are of robot {logs.robot}")
    named = logs.robot or robot
    if named and named not in saved.robot_names:
        source = "the logs' robot column" if logs.robot else "detect.robot"
        raise ConfigError(f"{saved.run_dir} trained a model for robot {saved.robot_names[0]}, but the logs are of "
                          f"robot {named} ({source}); use a run trained on {named}")
    return named or saved.robot_names[0]


def start_times(ids: np.ndarray, saved: SavedRun, outcomes: pd.DataFrame | None, from_onset: bool) -> pd.Series:
    """Per trajectory, the first sample the detector sees: the run's selection (``first_sample_time``) where the
    outcomes give the fault type and onset and ``from_onset``; else the transient cut."""
    t0 = pd.Series(saved.eval.t_transient, index=pd.Index(ids, name="trajectory_id"), dtype=float)
    if outcomes is None or not from_onset:
        return t0
    info = outcomes.set_index("trajectory_id").reindex(ids)
    return pd.Series([first_sample_time(saved.eval, str(r.fault_type), float(r.onset)) for r in info.itertuples()],
                     index=t0.index, dtype=float)


def fed_samples(features: pd.DataFrame, t_start: pd.Series, n_window: int, period: float) -> pd.DataFrame:
    """The samples fed to the detector (from each trajectory's start), sorted; DatasetError for one shorter than
    a window."""
    kept = features[features["t"].to_numpy() >= t_start.reindex(features["trajectory_id"]).to_numpy()]
    kept = kept.sort_values(["trajectory_id", "t"], kind="stable")
    counts = kept.groupby("trajectory_id").size().reindex(t_start.index, fill_value=0)
    short = counts[counts < n_window]
    if not short.empty:
        tid = short.index[0]
        raise DatasetError(f"trajectory {tid} has {short.iloc[0]} samples at the model's period {period:g} s from "
                           f"t = {t_start[tid]:g} s, fewer than one window (n_window={n_window}, "
                           f"{n_window * period:.3g} s){f'; {len(short)} such trajectories' if len(short) > 1 else ''}")
    return kept


def decisions(saved: SavedRun, windows: Windows) -> np.ndarray:
    """The model's decision value of each window (> 0 safe)."""
    if isinstance(saved.model, MulticlassDetector):
        return saved.model.decision_function(windows)
    return saved.model.decision_function(windows.X)


def declaration_table(kept: pd.DataFrame, windows: Windows, decision: np.ndarray, n_monitor: int) -> pd.DataFrame:
    """Per fed sample: ``trajectory_id, t``, the decision of the window ending there (NaN before the first full
    window), the latched declaration, and the trajectory's ``t_declare`` (NaN: never)."""
    tid = kept["trajectory_id"].to_numpy()
    starts = np.flatnonzero(np.r_[True, tid[1:] != tid[:-1]])
    ends = np.r_[starts[1:], len(tid)]
    ends_of_windows = np.concatenate([np.arange(a + windows.n_window - 1, b) for a, b in zip(starts, ends,
                                                                                            strict=True)])
    value = np.full(len(kept), np.nan)
    value[ends_of_windows] = decision
    faulty = faulty_from_decision(decision)
    hit = pd.Series(faulty_run_lengths(faulty, windows.trajectory_id) >= n_monitor)
    latched = hit.groupby(windows.trajectory_id).cummax().to_numpy(dtype=bool)
    declared = np.zeros(len(kept), dtype=bool)
    declared[ends_of_windows] = latched
    t_declare = declaration_times(windows, faulty, n_monitor)
    table = pd.DataFrame({"trajectory_id": tid, "t": kept["t"].to_numpy(dtype=float), "decision": value,
                          "declared": declared})
    table["t_declare"] = t_declare.reindex(tid).to_numpy(dtype=float)
    return table[list(DECLARATION_COLUMNS)]


def per_trajectory(declarations: pd.DataFrame) -> pd.DataFrame:
    """``trajectory_id, t_declare``: one row per trajectory."""
    return declarations.groupby("trajectory_id", sort=True)["t_declare"].first().reset_index()


def score(saved: SavedRun, declared: pd.DataFrame, outcomes: pd.DataFrame, instants: pd.DataFrame
          ) -> tuple[pd.DataFrame, dict[str, Any]]:
    """``(predictions, the scores)``: each trajectory's outcome, the rates and lead (the project's metrics), the
    oracle on the model's instants, and the model's own in-domain fold beside them."""
    table = outcomes.merge(declared, on="trajectory_id", how="inner", validate="one_to_one")
    table["outcome"] = classify_outcomes(table)
    # the time to fall is not predicted on logs (a run's ttf_fold<k> model is for +experiment=animate)
    predictions = table.assign(detector=saved.detector, fold=saved.fold, ttf_at_declare=np.nan)
    predictions = predictions[list(PREDICTION_COLUMNS)]
    metrics = outcome_metrics(predictions)
    tp = predictions[predictions["outcome"] == "TP"]
    lead = (tp["t_fall"] - tp["t_declare"]).to_numpy(dtype=float)
    oracle = oracle_lead_times(instants, table)
    bound = float(oracle["lead_time"].mean()) if len(oracle) else float("nan")
    scores = {
        "metrics": metrics.to_dict(),
        "lead_time": {"mean": metrics.mean_lead_time, "median": float(np.median(lead)) if lead.size else None,
                      "min": float(lead.min()) if lead.size else None, "max": float(lead.max()) if lead.size else None,
                      "std": float(lead.std()) if lead.size else None, "n": int(lead.size)},
        "oracle": {"mean_lead_time": bound, "n_fall": int(len(oracle)),
                   "lead_fraction": metrics.mean_lead_time / bound if bound > 0 else None},
        "in_domain": saved.fold_result,
    }
    return predictions, scores


def summary_lines(saved: SavedRun, n_logs: int, declared: pd.DataFrame, scores: dict[str, Any] | None) -> list[str]:
    """What the job prints: how many logs declared, and with outcomes the rates, lead and oracle beside the run's."""
    n_declared = int(np.isfinite(declared["t_declare"]).sum())
    lines = [f"{saved.detector} fold {saved.fold} of {saved.run_dir}: {n_declared} of {n_logs} logs declared a fall"]
    if scores is not None:
        m, own = scores["metrics"], scores["in_domain"]
        lines.append(f"{'':<10}{'FPR':>8}{'FNR':>8}{'early':>8}{'lead (s)':>10}")
        lines.append(f"{'logs':<10}{m['fpr']:>8.3f}{m['fnr']:>8.3f}{m['early_alarm_rate']:>8.3f}"
                     f"{m['mean_lead_time']:>10.3f}   oracle {scores['oracle']['mean_lead_time']:.3f} s")
        lines.append(f"{'in domain':<10}{own['fpr']:>8.3f}{own['fnr']:>8.3f}{own['early_alarm_rate']:>8.3f}"
                     f"{own['mean_lead_time']:>10.3f}   (the run's test fold {saved.fold})")
    return lines


def check_detect_config(cfg: RunConfig) -> None:
    d = cfg.detect
    if not d.logs:
        raise ConfigError("choose the logs: detect.logs=PATH (a Parquet or CSV log, a ROS 2 bag, or a folder of them)")
    if not d.model:
        raise ConfigError("choose the model: detect.model=RUN_DIR (a run of +experiment=abrupt|incipient|both|...)")
    if d.fold < 1:
        raise ConfigError(f"detect.fold must be >= 1 (folds are numbered from 1), got {d.fold}")


def read_detect_logs(cfg: RunConfig, saved: SavedRun) -> LogSet:
    """``detect.logs``: log tables (:func:`~falldet.logs.tables.read_logs`) or ROS 2 bags read through the topic map
    ``ros=NAME`` (:func:`~falldet.logs.ros.bags.read_bags`, the model's foot, period and window for its checks)."""
    d = cfg.detect
    bags = bag_paths(d.logs)
    if bags is None:
        return read_logs(d.logs, d.outcomes or None)
    from falldet.logs.ros.read import read_bags

    heel, toe = saved.load_robot().foot_points()
    return read_bags(bags, cfg.ros, foot_points=(float(heel[0]), float(toe[0])), period=saved.period,
                     n_window=saved.n_window, t_start=saved.eval.t_transient, outcomes=d.outcomes or None)


def detect_logs(saved: SavedRun, logs: LogSet, from_onset: bool, timings: Timings
                ) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """``(resampled log, fed samples, declarations)``: the training run's chain on checked logs, timed by stage."""
    columns = check_logs(logs, saved.sensing, saved.period)
    rates = all(c in columns for c in LOG_OPTIONAL_MEASURED_COLUMNS)
    if saved.sensing == "realistic" and not rates and abs(saved.sensor_period - saved.period) > 1e-12:
        raise DatasetError(f"the logs have no joint rates {list(LOG_OPTIONAL_MEASURED_COLUMNS)}, and this model's "
                           f"sensors differenced the encoders every sensors.period={saved.sensor_period:g} s, not at "
                           f"its {saved.period:g} s period: give the joint rates in the logs")
    robot = saved.load_robot()
    with timings.stage("resample"):
        resampled, samples = model_samples(logs.samples, columns, sensing=saved.sensing, period=saved.period,
                                           cutoff=saved.velocity_cutoff, robot=robot)
    with timings.stage("features"):
        features = compute_features(samples, robot)
    with timings.stage("detect"):
        starts = start_times(logs.trajectory_ids, saved, logs.outcomes, from_onset)
        kept = fed_samples(features, starts, saved.n_window, saved.period)
        windows = make_windows(kept, saved.feature_names, saved.n_window)
        declarations = declaration_table(kept, windows, decisions(saved, windows), saved.eval.n_monitor)
    return resampled, kept, declarations


def run_detect(cfg: RunConfig, run_dir: Path, config_yaml: str = "") -> dict[str, Any]:
    """The ``detect`` job: checks, detection, then the run directory's files; returns results.json's dict."""
    started, timings = time.perf_counter(), Timings()
    check_detect_config(cfg)
    d = cfg.detect
    with timings.stage("read"):
        saved = load_saved_run(d.model, d.detector, d.fold)
        logs = read_detect_logs(cfg, saved)
        robot_name = check_robot(saved, logs, d.robot)
    resampled, kept, declarations = detect_logs(saved, logs, d.from_onset, timings)
    declared = per_trajectory(declarations)
    results: dict[str, Any] = {
        "experiment": "detect", "logs": str(Path(d.logs).resolve()), "files": [p.name for p in logs.files],
        "model": str(saved.run_dir.resolve()), "trained_by": saved.job, "detector": saved.detector,
        "fold": saved.fold, "sensing": saved.sensing, "robot": robot_name, "period": saved.period,
        "features": list(saved.feature_names), "n_window": saved.n_window, "n_monitor": saved.eval.n_monitor,
        "from_onset": bool(d.from_onset and logs.outcomes is not None), "n_trajectories": int(len(declared)),
        "n_log_samples": int(len(logs.samples)), "n_samples": int(len(resampled)), "n_fed": int(len(kept)),
        "n_declared": int(np.isfinite(declared["t_declare"]).sum()),
    }
    scores, predictions = None, None
    if logs.outcomes is not None:
        predictions, scores = score(saved, declared, logs.outcomes, resampled[["trajectory_id", "t"]])
        results |= scores
    with timings.stage("write"):
        results["timings"] = timings.stages | {"total": time.perf_counter() - started}
        write_outputs(Path(run_dir), declarations, predictions, results)
    for line in summary_lines(saved, len(declared), declared, scores):
        print(line)
    print(f"run dir: {Path(run_dir).resolve()}")
    return results


def write_outputs(run_dir: Path, declarations: pd.DataFrame, predictions: pd.DataFrame | None,
                  results: dict[str, Any]) -> None:
    """declarations.parquet, predictions.parquet (with outcomes), then results.json; each atomically."""
    run_dir.mkdir(parents=True, exist_ok=True)
    write_table_atomic(declarations, run_dir / "declarations.parquet")
    if predictions is not None:
        write_table_atomic(predictions, run_dir / "predictions.parquet")
    write_text_atomic(json.dumps(to_jsonable(results), indent=2, allow_nan=False) + "\n", run_dir / "results.json")


__all__ = [
    "check_detect_config",
    "check_robot",
    "declaration_table",
    "decisions",
    "detect_logs",
    "fed_samples",
    "per_trajectory",
    "read_detect_logs",
    "run_detect",
    "score",
    "start_times",
    "summary_lines",
    "write_outputs",
]
