"""Detectors trained on falldet's data, scored on logs from another simulator, beside their own test folds.

For each training run (``NAME=RUN_DIR``), each detector and each fold, the ``+experiment=detect``
job's own chain (:func:`falldet.experiments.runs.detect.detect_logs` and ``score``: the same checks,
resampling, estimator, features, windows and latch as the command) on one log folder read once,
such as the 200 + 200 MuJoCo logs of ``+experiment=mujoco_logs``. Prints, per run and detector,
the fold means on the logs (FPR, FNR, early alarms, lead, the oracle on the logs, lead / oracle)
beside the same folds in domain (each run's results.json: its own test folds and their oracle),
then the same per fault type on the logs. ``--out DIR`` keeps every prediction (one row per run,
detector, fold and log) and the table as CSV. ``--shift`` adds, per run, how far each of its
detectors' features sits on the logs from where the run's own data set puts it (the same chain on
both: the data set written as logs), standing before the push and on the safe trajectories.

    python benchmarks/transfer_mujoco.py --logs RUN/logs --run rigid=outputs/both/A --run compliant=... \\
        [--detectors svm ward threshold] [--folds 1 2 3 4 5] [--out DIR] [--shift]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.data.store import read_dataset
from falldet.experiments.app.artifacts import Timings
from falldet.experiments.runs.detect import check_robot, detect_logs, per_trajectory, score
from falldet.experiments.runs.saved_run import SavedRun, load_saved_run
from falldet.learn.metrics.outcomes import outcome_metrics
from falldet.logs.tables import LogSet, outcomes_of, read_logs, samples_to_logs


def in_domain(run_dir: Path, detector: str, folds: list[int]) -> dict[str, float]:
    """The fold means of the run's own test folds (its results.json), with its oracle over the same folds."""
    results = json.loads((run_dir / "results.json").read_text(encoding="utf-8"))
    entries = {int(f["fold"]): f for f in results["detectors"][detector]["folds"]}
    oracle = {int(f["fold"]): f["mean_lead_time"] for f in results["oracle"]["folds"]}
    mean = {k: float(np.nanmean([entries[f][k] for f in folds])) for k in ("fpr", "fnr", "early_alarm_rate",
                                                                             "mean_lead_time")}
    return mean | {"oracle": float(np.nanmean([oracle[f] for f in folds]))}


def dataset_as_logs(saved: SavedRun) -> LogSet:
    """The run's own data set as a log set of its sensing (what the run trained and tested on)."""
    results = json.loads((saved.run_dir / "results.json").read_text(encoding="utf-8"))
    trajectories, samples = read_dataset(Path(results["dataset"]))
    logs = samples_to_logs(samples, saved.sensing)
    return LogSet(logs.assign(_file="dataset", _row=np.arange(len(logs))), (), outcomes_of(trajectories), None)


def phases(fed: pd.DataFrame, outcomes: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """The fed samples standing before an abrupt push (from the transient cut), and those of safe trajectories."""
    info = outcomes.set_index("trajectory_id").reindex(fed["trajectory_id"])
    abrupt = (info["fault_type"] == "abrupt").to_numpy()
    before = abrupt & (fed["t"].to_numpy() < info["onset"].to_numpy())
    return {"standing": fed[before], "safe": fed[~info["fell"].to_numpy(dtype=bool)]}


def feature_shift(name: str, saved: SavedRun, logs: LogSet, features: list[str]) -> list[str]:
    """Markdown rows: per phase and feature, the median on the data set and on the logs, and the logs' median
    shift in units of the data set's 1-99 % range (the span the SVM's and Ward's min-max scaling sees)."""
    _, fed_logs, _ = detect_logs(saved, logs, True, Timings())
    domain = dataset_as_logs(saved)
    _, fed_domain, _ = detect_logs(saved, domain, True, Timings())
    ours, theirs = phases(fed_domain, domain.outcomes), phases(fed_logs, logs.outcomes)
    rows = []
    for phase in ("standing", "safe"):
        for f in features:
            a, b = ours[phase][f].to_numpy(dtype=float), theirs[phase][f].to_numpy(dtype=float)
            span = np.percentile(ours["safe"][f], 99) - np.percentile(ours["safe"][f], 1)
            shift = (np.median(b) - np.median(a)) / span if span > 0 else float("nan")
            rows.append(f"| {name} | {phase} | {f} | {np.median(a):.4g} | {np.percentile(a, 5):.4g} .. "
                        f"{np.percentile(a, 95):.4g} | {np.median(b):.4g} | {np.percentile(b, 5):.4g} .. "
                        f"{np.percentile(b, 95):.4g} | {shift:+.3f} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", required=True, help="a log folder with its outcomes")
    parser.add_argument("--run", action="append", required=True, help="NAME=RUN_DIR of a training run")
    parser.add_argument("--detectors", nargs="+", default=["svm", "ward", "threshold"])
    parser.add_argument("--folds", nargs="+", type=int, default=[1, 2, 3, 4, 5])
    parser.add_argument("--out", default="", help="a folder for predictions.parquet and transfer.csv")
    parser.add_argument("--shift", action="store_true", help="the features on the logs against the data set")
    args = parser.parse_args()
    start = time.perf_counter()
    logs = read_logs(args.logs)
    if logs.outcomes is None:
        raise SystemExit(f"{args.logs}: no outcomes table, nothing to score")
    rows, predictions = [], []
    for spec in args.run:
        name, _, run_dir = spec.partition("=")
        for detector in args.detectors:
            fold_rows = []
            for fold in args.folds:
                saved = load_saved_run(run_dir, detector, fold)
                check_robot(saved, logs, "")
                resampled, _, declarations = detect_logs(saved, logs, True, Timings())
                table, scores = score(saved, per_trajectory(declarations), logs.outcomes,
                                      resampled[["trajectory_id", "t"]])
                predictions.append(table.assign(run=name))
                m = scores["metrics"]
                fold_rows.append({"fpr": m["fpr"], "fnr": m["fnr"], "early_alarm_rate": m["early_alarm_rate"],
                                  "mean_lead_time": m["mean_lead_time"], "oracle": scores["oracle"]["mean_lead_time"]})
            logs_mean = pd.DataFrame(fold_rows).mean()
            own = in_domain(Path(run_dir), detector, args.folds)
            rows.append({"run": name, "detector": detector, "folds": len(args.folds),
                         **{f"logs_{k}": float(v) for k, v in logs_mean.items()},
                         **{f"domain_{k}": v for k, v in own.items()}})
            print(f"  {name} {detector}: done ({time.perf_counter() - start:.0f} s)", flush=True)
    table = pd.DataFrame(rows)
    every = pd.concat(predictions, ignore_index=True)
    n_logs, n_fell = len(logs.outcomes), int(logs.outcomes["fell"].sum())
    print(f"\n{n_logs} logs ({n_fell} fell), folds {args.folds} (fold means); {time.perf_counter() - start:.0f} s")
    print("| run | detector | logs FPR | FNR | early | lead (s) | oracle (s) | lead / oracle "
          "| in domain FPR | FNR | lead (s) | oracle (s) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in table.itertuples():
        print(f"| {r.run} | {r.detector} | {r.logs_fpr:.3f} | {r.logs_fnr:.3f} | {r.logs_early_alarm_rate:.3f} "
              f"| {r.logs_mean_lead_time:.3f} | {r.logs_oracle:.3f} | {r.logs_mean_lead_time / r.logs_oracle:.2f} "
              f"| {r.domain_fpr:.3f} | {r.domain_fnr:.3f} | {r.domain_mean_lead_time:.3f} | {r.domain_oracle:.3f} |")
    print("\nOn the logs, by fault type (all folds pooled):")
    print("| run | detector | fault | FPR | FNR | early | lead (s) |")
    print("|---|---|---|---:|---:|---:|---:|")
    for (run, detector, fault), group in every.groupby(["run", "detector", "fault_type"], sort=False):
        m = outcome_metrics(group)
        print(f"| {run} | {detector} | {fault} | {m.fpr:.3f} | {m.fnr:.3f} | {m.early_alarm_rate:.3f} "
              f"| {m.mean_lead_time:.3f} |")
    if args.shift:
        print("\nFeatures, data set against logs (standing: abrupt trajectories before the push; safe: every "
              "fed sample of the safe trajectories; shift: median difference / the data set's 1-99 % range "
              "on safe trajectories):")
        print("| run | phase | feature | data set median | p5 .. p95 | logs median | p5 .. p95 | shift |")
        print("|---|---|---|---:|---:|---:|---:|---:|")
        for spec in args.run:
            name, _, run_dir = spec.partition("=")
            saved = load_saved_run(run_dir, args.detectors[0], args.folds[0])
            for row in feature_shift(name, saved, logs, list(saved.feature_names)):
                print(row)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        every.to_parquet(out / "predictions.parquet", index=False)
        table.to_csv(out / "transfer.csv", index=False)


if __name__ == "__main__":
    main()
