"""``+experiment=detect``: a saved detector run on logs (docs/logs.md); declarations out, and a score with outcomes.

``detect.logs=PATH`` (a log table or a folder of them, :mod:`falldet.logs.tables`; or ROS 2 bags read through the
topic map ``ros=NAME``, :mod:`falldet.logs.ros.read`),
``detect.model=RUN_DIR`` (a finished training run, loaded by :mod:`falldet.experiments.runs.saved_run`),
``detect.detector``, ``detect.fold``. The chain is the training run's own
(:class:`~falldet.learn.chain.FittedChain`): every check of the logs first (nothing is written
for a bad log), then each trajectory held at the model's sample instants
(:mod:`falldet.logs.resample`), and the chain's steps: the state estimate for a model trained
with ``sensors=realistic``, the features (dimensionless if so trained), the selection's first
sample (the transient cut; an incipient fault's onset when the outcomes say so and
``detect.from_onset``), sliding windows, the model's decision values and the latched
declaration. Windows end at a sample and hold only earlier ones, so scoring them at once gives
the decisions a detector streaming the samples gives (the online
:class:`~falldet.sim.blocks.detector.FallDetector` block, tested equal).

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
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from falldet.data.store import write_table_atomic, write_text_atomic
from falldet.errors import ConfigError, DatasetError
from falldet.experiments.app.artifacts import Timings, to_jsonable
from falldet.experiments.app.config import RunConfig
from falldet.experiments.runs.detect_whole import is_whole_log, log_kinematics, whole_inputs
from falldet.experiments.runs.saved_run import SavedRun, load_saved_run
from falldet.learn.metrics.bounds import oracle_lead_times
from falldet.learn.metrics.outcomes import classify_outcomes, outcome_metrics
from falldet.logs.resample import add_contact_modes, add_joint_rates, resample
from falldet.logs.ros.check_map import check_map_names
from falldet.logs.ros.discover import bag_paths
from falldet.logs.tables import LogSet, check_logs, read_logs
from falldet.schema import LOG_OPTIONAL_MEASURED_COLUMNS, PREDICTION_COLUMNS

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
    """Per trajectory, the first sample the detector sees: the chain's selection start where the outcomes give
    the fault type and onset and ``from_onset``; else the transient cut."""
    chain = saved.chain
    t0 = pd.Series(chain.t_transient, index=pd.Index(ids, name="trajectory_id"), dtype=float)
    if outcomes is None or not from_onset:
        return t0
    info = outcomes.set_index("trajectory_id").reindex(ids)
    return pd.Series([chain.start_time(str(r.fault_type), float(r.onset)) for r in info.itertuples()],
                     index=t0.index, dtype=float)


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
    """Clear errors for a detect job without logs or a model, or with a fold below 1 (before reading anything)."""
    d = cfg.detect
    if not d.logs:
        raise ConfigError("choose the logs: detect.logs=PATH (a Parquet or CSV log, a ROS 2 bag, or a folder of them)")
    if not d.model:
        raise ConfigError("choose the model: detect.model=RUN_DIR (a run of +experiment=abrupt|incipient|both|...)")
    if d.fold < 1:
        raise ConfigError(f"detect.fold must be >= 1 (folds are numbered from 1), got {d.fold}")


def read_detect_logs(cfg: RunConfig, saved: SavedRun) -> LogSet:
    """``detect.logs``: log tables (:func:`~falldet.logs.tables.read_logs`) or ROS 2 bags read through the topic map
    ``ros=NAME`` (:func:`~falldet.logs.ros.read.read_bags`, the model's foot, period and window for its checks)."""
    d = cfg.detect
    bags = bag_paths(d.logs)
    if bags is None:
        return replace(read_logs(d.logs, d.outcomes or None), stamps=str(d.stamps))
    from falldet.logs.ros.read import read_bags

    heel, toe = saved.load_robot().foot_points()
    return read_bags(bags, cfg.ros, foot_points=(float(heel[0]), float(toe[0])), period=saved.period,
                     n_window=saved.n_window, t_start=saved.chain.t_transient, outcomes=d.outcomes or None)


def held_samples(saved: SavedRun, logs: LogSet, columns: tuple[str, ...]) -> pd.DataFrame:
    """The logs held at the model's instants (:mod:`falldet.logs.resample`), completed as the run's samples were:
    joint rates filtered from the encoders (realistic), or contact modes from the forces (ideal)."""
    held = resample(logs.samples, saved.period, columns)
    if saved.sensing == "realistic":
        return add_joint_rates(held, saved.period, saved.velocity_cutoff)
    return add_contact_modes(held)


def publication_times(logs: LogSet, saved: SavedRun) -> LogSet:
    """The logs with ``t`` the publication times the model learnt on: acquisition times plus its sensors' delay
    (``sensors.delay`` samples of ``sensors.period``; a data set's row holds the measurement taken that long before)."""
    if logs.stamps != "acquisition" or saved.sensor_delay == 0:
        return logs
    shifted = logs.samples.assign(t=logs.samples["t"].to_numpy(dtype=float) + saved.sensor_delay * saved.sensor_period)
    return replace(logs, samples=shifted, stamps="publication")


def detect_logs(saved: SavedRun, logs: LogSet, from_onset: bool, timings: Timings, kinematics: Any = None
                ) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """``(resampled log, fed samples, declarations)``: the training run's chain on checked logs, timed by stage;
    a whole robot's logs through ``kinematics`` (:mod:`falldet.experiments.runs.detect_whole`, its model's robot
    when None)."""
    logs = publication_times(logs, saved)
    if is_whole_log(logs):
        resampled, inputs = whole_inputs(saved, logs, kinematics or log_kinematics(saved), timings)
    else:
        resampled, inputs = _planar_inputs(saved, logs, timings)
    chain = saved.chain
    with timings.stage("detect"):
        starts = start_times(logs.trajectory_ids, saved, logs.outcomes, from_onset)
        kept = chain.fed_samples(inputs, starts)
        declarations = chain.declarations(kept)
    return resampled, kept, declarations


def _planar_inputs(saved: SavedRun, logs: LogSet, timings: Timings) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(resampled log, the chain's per-sample inputs)`` of a planar robot's logs, checked first."""
    columns = check_logs(logs, saved.sensing, saved.period, robot=saved.load_robot())  # the model's robot
    rates = all(c in columns for c in LOG_OPTIONAL_MEASURED_COLUMNS)
    if saved.sensing == "realistic" and not rates and abs(saved.sensor_period - saved.period) > 1e-12:
        raise DatasetError(f"the logs have no joint rates {list(LOG_OPTIONAL_MEASURED_COLUMNS)}, and this model's "
                           f"sensors differenced the encoders every sensors.period={saved.sensor_period:g} s, not at "
                           f"its {saved.period:g} s period: give the joint rates in the logs")
    with timings.stage("resample"):
        resampled = held_samples(saved, logs, tuple(columns))
    with timings.stage("features"):
        return resampled, saved.chain.inputs.table(resampled)


def _kinematic_bags(cfg: RunConfig) -> bool:
    """``detect.logs`` are bags and their map reads them through a whole robot's URDF."""
    return bag_paths(cfg.detect.logs) is not None and cfg.ros.kinematic


def run_detect(cfg: RunConfig, run_dir: Path, config_yaml: str = "") -> dict[str, Any]:
    """The ``detect`` job: checks, detection, then the run directory's files; returns results.json's dict."""
    started, timings = time.perf_counter(), Timings()
    check_detect_config(cfg)
    d = cfg.detect
    with timings.stage("read"):
        saved = load_saved_run(d.model, d.detector, d.fold)
        kinematics = log_kinematics(saved, cfg.ros.whole) if _kinematic_bags(cfg) else None
        if kinematics is not None:  # the map's names against the URDF before any bag is read
            check_map_names(cfg.ros, kinematics)
        logs = read_detect_logs(cfg, saved)
        robot_name = check_robot(saved, logs, d.robot)
    resampled, kept, declarations = detect_logs(saved, logs, d.from_onset, timings, kinematics)
    declared = per_trajectory(declarations)
    results: dict[str, Any] = {
        "experiment": "detect", "logs": str(Path(d.logs).resolve()), "files": [p.name for p in logs.files],
        "model": str(saved.run_dir.resolve()), "trained_by": saved.job, "detector": saved.detector,
        "fold": saved.fold, "sensing": saved.sensing, "robot": robot_name, "period": saved.period,
        "features": list(saved.feature_names), "n_window": saved.n_window, "n_monitor": saved.chain.n_monitor,
        "from_onset": bool(d.from_onset and logs.outcomes is not None), "n_trajectories": int(len(declared)),
        "n_log_samples": int(len(logs.samples)), "n_samples": int(len(resampled)), "n_fed": int(len(kept)),
        "n_declared": int(np.isfinite(declared["t_declare"]).sum()),
        "stamps": logs.stamps, "sensor_delay_s": saved.sensor_delay * saved.sensor_period,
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
    "detect_logs",
    "held_samples",
    "publication_times",
    "per_trajectory",
    "read_detect_logs",
    "run_detect",
    "score",
    "start_times",
    "summary_lines",
    "write_outputs",
]
