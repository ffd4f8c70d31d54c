"""Stage times of an experiment and per-sample online detection time of its trained detectors.

Runs ``python -m falldet.run +experiment=both`` (or another experiment, with extra
overrides) from the current working directory, so the data set cache under
``outputs/datasets`` is reused when present; or, with ``--run-dir``, reads a finished
run. Prints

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
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.data.store import read_dataset
from falldet.experiments.artifacts import load_model
from falldet.learn.detectors import OnlineDetector
from falldet.learn.features import compute_features
from falldet.learn.windows import select_samples

TARGET_US = {"svm": 1000.0, "ward": 50.0}


def run(experiment: str, overrides: list[str]) -> tuple[Path, float]:
    """Run the experiment through the CLI; returns (run dir, wall time)."""
    start = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "falldet.run", f"+experiment={experiment}", *overrides],
                            capture_output=True, text=True)
    wall = time.perf_counter() - start
    if result.returncode != 0:
        sys.exit(f"the experiment failed:\n{result.stderr[-3000:]}")
    match = re.search(r"^run dir: (.+)$", result.stdout, re.MULTILINE)
    if not match:
        sys.exit(f"no 'run dir:' line in the output:\n{result.stdout[-2000:]}")
    return Path(match.group(1)), wall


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run-dir", type=Path, help="read this finished run instead of running one")
    parser.add_argument("--experiment", default="both")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides passed to the experiment")
    args = parser.parse_args()
    if args.run_dir is not None:
        run_dir, wall = args.run_dir, None
    else:
        run_dir, wall = run(args.experiment, args.overrides)
    timings = json.loads((run_dir / "timings.json").read_text())
    print(f"run: {run_dir}")
    if wall is not None:
        print(f"wall time of the whole command (start-up, data set, experiment): {wall:.1f} s")
    print(f"{timings['n_trajectories']} trajectories, {timings['n_windows']} windows\n")
    print(stage_table(timings))
    print("\nonline detection, per sample (fold 1 model, every sample of its test trajectories):")
    print(online_times(run_dir).to_string(index=False, float_format=lambda v: f"{v:.1f}"))


if __name__ == "__main__":
    main()
