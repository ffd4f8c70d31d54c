"""Stage times of an experiment and per-sample online detection time of its trained detectors.

Runs ``python -m falldet.run +experiment=both`` (or another experiment, with extra
overrides) from the current working directory, so the data set cache under
``outputs/datasets`` is reused when present; or, with ``--run-dir``, reads a finished
run; or, with ``--small``, runs the test suite's shared small configuration (``+experiment=abrupt``
on 40 + 40 trajectories, 2 folds, TLT step 0.3 s) from scratch ``--repeats`` times, each in a
fresh temporary directory (the data set simulated too). Prints

- the wall time of each command and their median (``--small``: the worst against its 120 s budget);
- the stage table from the run's ``timings.json`` (data set, features, relevance,
  windows; per detector and fold: TLT search wall time, number of fits, time in fits,
  time scoring train + validation, test evaluation);
- the per-sample time of :class:`falldet.learn.detectors.OnlineDetector` (median, 90th and
  99th percentile over every sample of the fold-1 test trajectories), for each detector,
  streaming the real feature samples through the saved fold-1 model, and checks that
  the streamed declarations equal ``predictions.parquet``.

Usage::

    python benchmarks/bench_pipeline.py                       # +experiment=both at full scale
    python benchmarks/bench_pipeline.py --run-dir outputs/both/<time>
    python benchmarks/bench_pipeline.py --experiment abrupt dataset.n_per_fault=40 eval.n_folds=2
    python benchmarks/bench_pipeline.py --small --repeats 3   # the tests' small run, from scratch
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.data.store import read_dataset
from falldet.experiments.app.artifacts import load_model
from falldet.learn.detectors import OnlineDetector
from falldet.learn.features import compute_features
from falldet.learn.windows import select_samples

TARGET_US = {"svm": 1000.0, "ward": 50.0}
#: The small configuration of the test suite's shared run (tests/helpers/cli.py) and its wall-time budget.
SMALL = ("dataset.n_per_fault=40", "eval.n_folds=2", "eval.tlt_step=0.3")
SMALL_BUDGET_S = 120.0


def run(experiment: str, overrides: list[str], cwd: Path | None = None) -> tuple[Path, float]:
    """Run the experiment through the CLI (in ``cwd``, default the current directory); returns (run dir, wall time)."""
    start = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "falldet.run", f"+experiment={experiment}", *overrides],
                            capture_output=True, text=True, cwd=cwd)
    wall = time.perf_counter() - start
    if result.returncode != 0:
        sys.exit(f"the experiment failed:\n{result.stderr[-3000:]}")
    match = re.search(r"^run dir: (.+)$", result.stdout, re.MULTILINE)
    if not match:
        sys.exit(f"no 'run dir:' line in the output:\n{result.stdout[-2000:]}")
    return Path(cwd or ".", match.group(1)), wall


def small_runs(repeats: int, scratch: Path, overrides: list[str]) -> tuple[Path, list[float]]:
    """The small configuration from scratch ``repeats`` times, each in its own directory under ``scratch``;
    returns the last run's directory and every wall time."""
    walls = []
    for k in range(repeats):
        cwd = scratch / f"repeat_{k}"
        cwd.mkdir()
        run_dir, wall = run("abrupt", [*SMALL, *overrides, f"dataset.root={cwd / 'datasets'}"], cwd=cwd)
        walls.append(wall)
    return run_dir, walls


def stage_table(timings: dict) -> str:
    """The stage and per-fold tables as text."""
    lines = [f"{'stage':<24}{'time (s)':>10}"]
    lines += [f"{name:<24}{seconds:>10.2f}" for name, seconds in timings["stages"].items()]
    lines += ["", f"{'detector':<9}{'fold':>5}{'train win':>10}{'TLT search':>11}{'fits':>5}{'fitting':>9}"
              f"{'scoring':>9}{'test eval':>10}   (s; search = fitting + scoring + labels)"]
    for name, entry in timings["detectors"].items():
        for f in entry["folds"]:
            lines.append(f"{name:<9}{f['fold']:>5}{f.get('n_train_windows', 0):>10}{f['search_s']:>11.2f}"
                         f"{f['n_fits']:>5}{f['fit_s']:>9.2f}{f['score_s']:>9.2f}{f['test_s']:>10.3f}")
        lines.append(f"{name:<9}{'all':>5}{'':>10}{sum(f['search_s'] for f in entry['folds']):>11.2f}"
                     f"{sum(f['n_fits'] for f in entry['folds']):>5}{sum(f['fit_s'] for f in entry['folds']):>9.2f}"
                     f"{sum(f['score_s'] for f in entry['folds']):>9.2f}"
                     f"{sum(f['test_s'] for f in entry['folds']):>10.3f}   wall {entry['total_s']:.1f} s")
    return "\n".join(lines)


def online_times(run_dir: Path, fold: int = 1) -> pd.DataFrame:
    """Per-sample OnlineDetector.update time of each detector's fold model over that fold's test trajectories."""
    results = json.loads((run_dir / "results.json").read_text())
    predictions = pd.read_parquet(run_dir / "predictions.parquet")
    trajectories, samples = read_dataset(Path(results["dataset"]))
    rows = []
    for name, entry in results["detectors"].items():
        path = run_dir / "models" / f"{name}_fold{fold}.skops"
        if not path.is_file():
            continue
        cfg = entry["config"]  # the evaluation settings, the features and the window length
        model = load_model(path)
        pred = predictions[(predictions["detector"] == name) & (predictions["fold"] == fold)].set_index("trajectory_id")
        ids = pred.index.to_numpy()
        feats = compute_features(samples[samples["trajectory_id"].isin(ids)])
        kept = select_samples(feats, trajectories[trajectories["trajectory_id"].isin(ids)],
                              t_transient=cfg["t_transient"], safe_duration=cfg["safe_duration"],
                              incipient_from_onset=cfg["incipient_from_onset"])
        online = OnlineDetector(model, n_window=cfg["n_window"], n_features=len(cfg["features"]),
                                n_monitor=cfg["n_monitor"])
        times, mismatches = [], 0
        for tid, group in kept.groupby("trajectory_id", sort=True):
            x_all = group[cfg["features"]].to_numpy(dtype=float)
            t_all = group["t"].to_numpy(dtype=float)
            online.reset()
            for x in x_all:
                start = time.perf_counter_ns()
                online.update(x)
                times.append(time.perf_counter_ns() - start)
            t_declare = t_all[online.declared_at] if online.declared else np.nan
            expected = pred.loc[tid, "t_declare"]
            mismatches += not (np.isclose(t_declare, expected) or (np.isnan(t_declare) and np.isnan(expected)))
        us = np.asarray(times) / 1e3
        rows.append({"detector": name, "samples": us.size, "median_us": np.median(us),
                     "p90_us": np.percentile(us, 90), "p99_us": np.percentile(us, 99),
                     "target_us": TARGET_US.get(name, np.nan), "declaration_mismatches": mismatches})
    return pd.DataFrame(rows)


def report(run_dir: Path, walls: list[float], budget: float | None) -> None:
    """The wall times, the stage table and the online detection times of one run."""
    timings = json.loads((run_dir / "timings.json").read_text())
    print(f"run: {run_dir}")
    if walls:
        print(f"{'command':<9}{'wall (s)':>10}   (start-up, data set, experiment)")
        print("\n".join(f"{k + 1:<9}{wall:>10.1f}" for k, wall in enumerate(walls)))
        worst, verdict = max(walls), ""
        if budget is not None:
            verdict = f"   worst {worst:.1f} s, budget {budget:.0f} s: {'ok' if worst <= budget else 'OVER'}"
        print(f"{'median':<9}{statistics.median(walls):>10.1f}{verdict}")
    print(f"{timings['n_trajectories']} trajectories, {timings['n_windows']} windows\n")
    print(stage_table(timings))
    print("\nonline detection, per sample (fold 1 model, every sample of its test trajectories):")
    print(online_times(run_dir).to_string(index=False, float_format=lambda v: f"{v:.1f}"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run-dir", type=Path, help="read this finished run instead of running one")
    parser.add_argument("--experiment", default="both")
    parser.add_argument("--small", action="store_true", help="the test suite's small configuration, from scratch")
    parser.add_argument("--repeats", type=int, default=1, help="with --small: how many fresh runs")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides passed to the experiment (after --small's)")
    args = parser.parse_args()
    if args.run_dir is not None:
        report(args.run_dir, [], None)
    elif args.small:
        with tempfile.TemporaryDirectory() as scratch:
            run_dir, walls = small_runs(args.repeats, Path(scratch), args.overrides)
            report(run_dir, walls, SMALL_BUDGET_S)
    else:
        run_dir, wall = run(args.experiment, args.overrides)
        report(run_dir, [wall], None)


if __name__ == "__main__":
    main()
