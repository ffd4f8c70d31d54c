"""Detectors trained on falldet's data, scored on logs from another simulator, beside their own test folds.

For each training run (``NAME=RUN_DIR``), each detector and each fold, the ``+experiment=detect``
job's own chain (:func:`falldet.experiments.detect.detect_logs` and ``score``: the same checks,
resampling, estimator, features, windows and latch as the command) on one log folder read once,
such as the 200 + 200 MuJoCo logs of ``+experiment=mujoco_logs``. Prints, per run and detector,
the fold means on the logs (FPR, FNR, early alarms, lead, the oracle on the logs, lead / oracle)
beside the same folds in domain (each run's results.json: its own test folds and their oracle),
then the same per fault type on the logs. ``--out DIR`` keeps every prediction (one row per run,
detector, fold and log) and the table as CSV.

    python benchmarks/transfer_mujoco.py --logs RUN/logs --run rigid=outputs/both/A --run compliant=... \\
        [--detectors svm ward threshold] [--folds 1 2 3 4 5] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.experiments.artifacts import Timings
from falldet.experiments.detect import check_robot, detect_logs, per_trajectory, score
from falldet.experiments.saved_run import load_saved_run
from falldet.learn.logs import read_logs
from falldet.learn.metrics import outcome_metrics


def in_domain(run_dir: Path, detector: str, folds: list[int]) -> dict[str, float]:
    """The fold means of the run's own test folds (its results.json), with its oracle over the same folds."""
    results = json.loads((run_dir / "results.json").read_text(encoding="utf-8"))
    entries = {int(f["fold"]): f for f in results["detectors"][detector]["folds"]}
    oracle = {int(f["fold"]): f["mean_lead_time"] for f in results["oracle"]["folds"]}
    mean = {k: float(np.nanmean([entries[f][k] for f in folds])) for k in ("fpr", "fnr", "early_alarm_rate",
                                                                             "mean_lead_time")}
    return mean | {"oracle": float(np.nanmean([oracle[f] for f in folds]))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", required=True, help="a log folder with its outcomes")
    parser.add_argument("--run", action="append", required=True, help="NAME=RUN_DIR of a training run")
    parser.add_argument("--detectors", nargs="+", default=["svm", "ward", "threshold"])
    parser.add_argument("--folds", nargs="+", type=int, default=[1, 2, 3, 4, 5])
    parser.add_argument("--out", default="", help="a folder for predictions.parquet and transfer.csv")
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
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        every.to_parquet(out / "predictions.parquet", index=False)
        table.to_csv(out / "transfer.csv", index=False)


if __name__ == "__main__":
    main()
