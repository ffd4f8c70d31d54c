"""``+experiment=detect`` on 400 logs: the command's wall time and its stages (target: within 60 s on 2 cores).

Trains a small realistic-sensing run (``+experiment=both``, 20 + 20 trajectories, 2 folds)
unless ``--model RUN_DIR`` is given, simulates 200 + 200 other trajectories
(``dataset.seed=1``) unless ``--dataset DIR`` (a data set) or ``--logs DIR`` (a log folder with its
outcomes, such as the MuJoCo logs of ``+experiment=mujoco_logs``) is given, writes them as logs, one Parquet
file per trajectory with the outcomes beside them (joint rates left out with
``--drop-rates``: computed from the encoders), then runs the command ``--repeats`` times
and prints the median wall time of the whole command (a fresh Python, imports and Hydra
included) and of each stage of the job (results.json's ``timings``), per log and per sample.

    python benchmarks/bench_detect.py [--repeats 3] [--detector svm] [--drop-rates] [--model RUN_DIR]
        [--dataset DIR | --logs DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from falldet.data.store import read_dataset
from falldet.logs.tables import outcomes_of, read_logs, samples_to_logs
from falldet.schema import LOG_OPTIONAL_MEASURED_COLUMNS, LOG_OUTCOME_COLUMNS

TRAIN = ("+experiment=both", "sensors=realistic", "dataset.n_per_fault=20", "dataset.chunk_size=20",
         "eval.n_folds=2", "eval.tlt_step=0.3", "parallel.n_jobs=2")


def falldet(cwd: Path, *args: str) -> str:
    """``python -m falldet.run ARGS``; its stdout (exits on failure)."""
    result = subprocess.run([sys.executable, "-m", "falldet.run", *args], cwd=cwd, capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit(f"falldet {' '.join(args)} failed:\n{result.stderr[-3000:]}")
    return result.stdout


def write_logs(dataset: Path, folder: Path, drop_rates: bool, *, is_logs: bool = False) -> int:
    """The data set (or a log folder, ``is_logs``) as measured logs, one Parquet file per trajectory with
    outcomes.parquet beside; the number of logs."""
    if is_logs:
        given = read_logs(dataset)
        if given.outcomes is None:
            sys.exit(f"--logs {dataset}: no outcomes table beside the logs")
        samples, outcomes = given.samples, given.outcomes[list(LOG_OUTCOME_COLUMNS)]
    else:
        trajectories, samples = read_dataset(dataset)
        outcomes = outcomes_of(trajectories)
    logs = samples_to_logs(samples, "realistic")
    if drop_rates:
        logs = logs.drop(columns=list(LOG_OPTIONAL_MEASURED_COLUMNS))
    folder.mkdir(parents=True, exist_ok=True)
    for tid, log in logs.groupby("trajectory_id"):
        log.to_parquet(folder / f"trajectory_{tid:04d}.parquet", index=False)
    outcomes.to_parquet(folder / "outcomes.parquet", index=False)
    return outcomes.shape[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--detector", default="svm")
    parser.add_argument("--model", default="", help="a training run directory (default: train a small one)")
    parser.add_argument("--dataset", default="", help="a realistic data set directory to use as logs")
    parser.add_argument("--logs", default="", help="a log folder with outcomes (measured columns) to use as logs")
    parser.add_argument("--n-per-fault", type=int, default=200)
    parser.add_argument("--drop-rates", action="store_true", help="logs without joint rates")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        model = Path(args.model) if args.model else work / "run"
        if not args.model:
            falldet(work, *TRAIN, f"dataset.root={work / 'datasets'}", f"hydra.run.dir={model}")
        dataset = args.logs or args.dataset
        if not dataset:
            out = falldet(work, "+experiment=dataset", "sensors=realistic", f"dataset.n_per_fault={args.n_per_fault}",
                          "dataset.seed=1", "parallel.n_jobs=2", f"dataset.root={work / 'datasets'}",
                          f"hydra.run.dir={work / 'dataset_run'}")
            dataset = re.search(r"^dataset: (.+)$", out, re.MULTILINE).group(1)
        n_logs = write_logs(Path(dataset), work / "logs", args.drop_rates, is_logs=bool(args.logs))
        walls, stages = [], []
        for k in range(args.repeats):
            start = time.perf_counter()
            falldet(work, "+experiment=detect", f"detect.logs={work / 'logs'}", f"detect.model={model}",
                    f"detect.detector={args.detector}", f"hydra.run.dir={work / f'detect{k}'}")
            walls.append(time.perf_counter() - start)
            results = json.loads((work / f"detect{k}" / "results.json").read_text())
            stages.append(results["timings"])
    n, n_log = results["n_samples"], results["n_log_samples"]
    print(f"{n_logs} logs ({n_log} log samples, {n} at the model's {results['period']} s), detector "
          f"{args.detector} ({len(results['features'])} features x {results['n_window']} samples), rates "
          f"{'computed' if args.drop_rates else 'from the logs'}; {args.repeats} repeats, {os.cpu_count()} CPUs")
    print(f"{'stage':<22}{'median s':>10}{'ms / log':>10}{'us / sample':>13}")
    rows = [("command (wall)", walls)] + [(name, [s[name] for s in stages]) for name in stages[0]]
    for name, values in rows:
        value = statistics.median(values)
        print(f"{name:<22}{value:>10.2f}{value / n_logs * 1e3:>10.2f}{value / n * 1e6:>13.1f}")
    print(f"FPR {results['metrics']['fpr']:.3f}, FNR {results['metrics']['fnr']:.3f}, lead "
          f"{results['metrics']['mean_lead_time']:.3f} s, oracle {results['oracle']['mean_lead_time']:.3f} s; "
          "target: the command within 60 s on 2 cores")


if __name__ == "__main__":
    main()
