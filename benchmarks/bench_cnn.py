"""The 1D CNN beside the paper's detectors on ``+experiment=both``: wall time (training included), rates, online cost.

Runs ``python -m falldet.run +experiment=both detectors=[svm,ward,threshold,cnn]`` (extra
Hydra overrides appended, e.g. ``sensors=realistic variability=randomized``) from the current
directory, so the data set cache under ``outputs/datasets`` is reused when present; or, with
``--run-dir``, reads a finished run. Prints

- the command's wall time against the 15 min budget (2 cores: ``parallel.n_jobs=2``, the default), and
  the CPU time of its process tree (user + system: on a machine shared with other jobs the wall
  time overstates the cost; half the CPU time is what 2 idle cores would need at least);
- each detector's fold means (FPR, FNR, lead time, its fraction of the oracle's, TLT) and
  evaluation wall time, then the stage table of ``timings.json``;
- the CNN's online cost: the fold-1 model streamed through
  :class:`~falldet.learn.detectors.OnlineDetector` over every raw-signal sample of the fold-1
  test trajectories (median, 90th, 99th percentile per sample), and whether the streamed
  declarations equal ``predictions.parquet``;
- with ``--ttf``, the CNN time-to-fall head (:class:`~falldet.learn.detectors.CNNRegressor`) on
  fold 1: trained on the training trajectories that fell (windows from the fault's onset to the
  fall, target ``t_fall - t`` clipped at ``--clip`` s), its mean and maximum absolute error on
  the test falls, over all such windows and at the CNN detector's declarations.

Usage::

    python benchmarks/bench_cnn.py                                       # ideal sensing, paper scale
    python benchmarks/bench_cnn.py sensors=realistic variability=randomized
    python benchmarks/bench_cnn.py --run-dir outputs/both/<time> --ttf
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from bench_pipeline import run, stage_table  # the benchmarks' own helpers (this script's directory)

from falldet.data.store import read_dataset
from falldet.experiments.app.artifacts import load_model
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import CNNRegressor, OnlineDetector
from falldet.learn.detectors.cnn import time_to_fall_target
from falldet.learn.evaluation import prepare_windows
from falldet.learn.model_selection.splits import split_folds
from falldet.learn.windows import Windows, select_samples, thin_windows

BUDGET_S = 15 * 60.0
DETECTORS = "detectors=[svm,ward,threshold,cnn]"


def summary_table(run_dir: Path) -> pd.DataFrame:
    """Each detector's fold means and its evaluation wall time."""
    results = json.loads((run_dir / "results.json").read_text())
    stages = json.loads((run_dir / "timings.json").read_text())["stages"]
    oracle = results["oracle"]["mean_lead_time"]
    rows = [{"detector": name, "fpr": s["fpr"], "fnr": s["fnr"], "lead_s": s["mean_lead_time"],
             "of_oracle": s["mean_lead_time"] / oracle, "tlt_s": s["training_lead_time"],
             "feasible": s["all_feasible"], "wall_s": stages[f"evaluate_{name}"]}
            for name, s in ((n, e["summary"]) for n, e in results["detectors"].items())]
    return pd.DataFrame(rows + [{"detector": "oracle", "lead_s": oracle, "of_oracle": 1.0}])


def run_data(run_dir: Path, name: str = "cnn") -> tuple[dict, EvalConfig, pd.DataFrame, pd.DataFrame]:
    """``(detector entry of results.json, its EvalConfig, trajectories of the run's fault types, samples)``."""
    results = json.loads((run_dir / "results.json").read_text())
    entry = results["detectors"][name]
    fields = {f.name for f in dataclasses.fields(EvalConfig)}
    ecfg = EvalConfig(**{k: v for k, v in entry["config"].items() if k in fields})
    trajectories, samples = read_dataset(Path(results["dataset"]))
    trajectories = trajectories[trajectories["fault_type"].isin(results["fault_types"])].reset_index(drop=True)
    return entry, ecfg, trajectories, samples


def online_cnn(run_dir: Path, fold: int = 1) -> dict:
    """Per-sample OnlineDetector.update time of the CNN's fold model, and declarations against predictions.parquet."""
    entry, ecfg, trajectories, samples = run_data(run_dir)
    names, n_window = entry["config"]["features"], entry["config"]["n_window"]
    pred = pd.read_parquet(run_dir / "predictions.parquet")
    pred = pred[(pred["detector"] == "cnn") & (pred["fold"] == fold)].set_index("trajectory_id")
    kept = select_samples(samples[samples["trajectory_id"].isin(pred.index)][["trajectory_id", "t", *names]],
                          trajectories, t_transient=ecfg.t_transient, safe_duration=ecfg.safe_duration,
                          incipient_from_onset=ecfg.incipient_from_onset)
    online = OnlineDetector(load_model(run_dir / "models" / f"cnn_fold{fold}.skops"), n_window, len(names),
                            ecfg.n_monitor)
    times, mismatches = [], 0
    for tid, group in kept.groupby("trajectory_id", sort=True):
        online.reset()
        for x in group[names].to_numpy(dtype=float):
            start = time.perf_counter_ns()
            online.update(x)
            times.append(time.perf_counter_ns() - start)
        t_declare = group["t"].to_numpy()[online.declared_at] if online.declared else np.nan
        expected = pred.loc[tid, "t_declare"]
        mismatches += not (np.isclose(t_declare, expected) or (np.isnan(t_declare) and np.isnan(expected)))
    us = np.asarray(times) / 1e3
    return {"samples": us.size, "median_us": float(np.median(us)), "p90_us": float(np.percentile(us, 90)),
            "p99_us": float(np.percentile(us, 99)), "trajectories": len(pred), "declaration_mismatches": mismatches}


def ttf_errors(run_dir: Path, clip: float, fold: int = 1) -> pd.DataFrame:
    """The CNN time-to-fall head on one fold: absolute errors over the test falls' windows and at declarations."""
    entry, ecfg, trajectories, samples = run_data(run_dir)
    names, n_window = entry["config"]["features"], entry["config"]["n_window"]
    windows = prepare_windows(samples[["trajectory_id", "t", *names]], trajectories, ecfg, feature_names=names,
                              n_window=n_window)
    split = split_folds(trajectories, ecfg.n_folds, val_fraction=ecfg.val_fraction, seed=ecfg.seed)[fold - 1]
    train = thin_windows(windows.for_trajectories(split.train), ecfg.train_stride)
    rows, target = time_to_fall_target(train, trajectories, clip=clip)
    start = time.perf_counter()
    model = CNNRegressor(n_window, random_state=ecfg.seed).fit(train.X[rows], target)
    fit_s = time.perf_counter() - start
    test = windows.for_trajectories(split.test)
    rows, target = time_to_fall_target(test, trajectories, clip=np.inf)
    predicted = model.predict(test.X[rows])
    pred = pd.read_parquet(run_dir / "predictions.parquet")
    declared = pred[(pred["detector"] == "cnn") & (pred["fold"] == fold) & (pred["outcome"] == "TP")]
    at = test_rows_at(test, rows, declared)
    out = []
    for label, mask in (("all windows", np.ones(rows.size, bool)), (f"actual <= {clip:g} s", target <= clip),
                        ("at declaration", at)):
        err = np.abs(predicted[mask] - target[mask])
        out.append({"windows": label, "n": int(mask.sum()), "mae_s": err.mean(), "median_s": np.median(err),
                    "max_s": err.max(), "fit_s": fit_s})
    return pd.DataFrame(out)


def test_rows_at(test: Windows, rows: np.ndarray, declared: pd.DataFrame) -> np.ndarray:
    """Mask over ``rows`` (falling test windows): the window ending at each trajectory's declaration."""
    when = dict(zip(declared["trajectory_id"], declared["t_declare"], strict=True))
    t_declare = np.array([when.get(tid, np.nan) for tid in test.trajectory_id[rows]])
    return np.isclose(test.t_end[rows], t_declare)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run-dir", type=Path, help="read this finished run instead of running one")
    parser.add_argument("--ttf", action="store_true", help="also the CNN time-to-fall head on fold 1")
    parser.add_argument("--clip", type=float, default=2.0, help="time-to-fall target clip (s), default 2")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides passed to +experiment=both")
    args = parser.parse_args()
    if args.run_dir is not None:
        run_dir = args.run_dir
    else:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        run_dir, wall = run("both", [DETECTORS, *args.overrides])
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        print(f"wall time {wall:.1f} s ({wall / 60:.1f} min), budget {BUDGET_S:.0f} s: "
              f"{'ok' if wall <= BUDGET_S else 'OVER'}; CPU time {cpu:.1f} s (process tree), "
              f"{cpu / 2:.1f} s on 2 cores at best")
    print(f"run: {run_dir}")
    fmt = {"float_format": lambda v: f"{v:.3f}", "index": False}
    print(summary_table(run_dir).to_string(**fmt))
    print("\n" + stage_table(json.loads((run_dir / "timings.json").read_text())))
    print("\nCNN online, per sample (fold 1 model, its test trajectories):", online_cnn(run_dir))
    if args.ttf:
        print("\nCNN time-to-fall head, fold 1 (test falls, windows from the onset):")
        print(ttf_errors(run_dir, args.clip).to_string(**fmt))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
