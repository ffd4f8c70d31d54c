"""Per-sample cost of the streaming multi-class detector (identifier + abrupt + incipient), from a multiclass run.

    python benchmarks/bench_multiclass.py RUN_DIR [--family svm] [--fold 1] [--n 20]

Loads the fold's three saved models from ``RUN_DIR/models``, streams ``--n`` test trajectories
of the run's data set through :class:`~falldet.learn.detectors.multiclass.MulticlassOnlineDetector`
sample by sample, checks that every declaration equals the run's (predictions.parquet), and
prints the median and 99th-percentile time per update (target: 1 ms).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.data.store import read_dataset
from falldet.experiments.app.artifacts import load_model
from falldet.learn.config import EvalConfig
from falldet.learn.detectors.multiclass import MulticlassDetector, MulticlassOnlineDetector
from falldet.learn.evaluation import prepare_windows
from falldet.learn.features import compute_features
from falldet.robots.model import Robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--family", default="svm")
    parser.add_argument("--fold", type=int, default=1)
    parser.add_argument("--n", type=int, default=20)
    args = parser.parse_args()
    results = json.loads((args.run_dir / "results.json").read_text())
    name = f"multiclass-{args.family}"
    entry = results["detectors"][name]
    fold = next(f for f in entry["folds"] if f["fold"] == args.fold)
    feats = fold["features"]
    parts = {p: load_model(args.run_dir / "models" / f"{name}_fold{args.fold}_{p}.skops")
             for p in ("identifier", "abrupt", "incipient")}
    model = MulticlassDetector(parts["identifier"], parts["abrupt"], parts["incipient"],
                               tuple(feats["identifier"]), tuple(feats["abrupt"]), tuple(feats["incipient"]))
    pool = tuple(dict.fromkeys(feats["identifier"] + feats["abrupt"] + feats["incipient"]))
    trajectories, samples = read_dataset(results["dataset"])
    pred = pd.read_parquet(args.run_dir / "predictions.parquet")
    pred = pred[(pred["detector"] == name) & (pred["fold"] == args.fold)].set_index("trajectory_id")
    ids = pred.index.to_numpy()[: args.n]
    cfg = EvalConfig(**{k: v for k, v in entry["config"].items() if k in EvalConfig.__dataclass_fields__})
    features_df = compute_features(samples[samples["trajectory_id"].isin(ids)], Robot.from_urdf())
    windows = prepare_windows(features_df, trajectories, cfg, feature_names=pool, n_window=entry["config"]["n_window"])
    n_window = windows.n_window
    online = MulticlassOnlineDetector(model, pool, n_window, cfg.n_monitor)
    times: list[float] = []
    for tid in ids:
        w = windows.for_trajectories([tid])
        if not len(w):
            continue
        stream = np.r_[w.X[0].reshape(n_window, -1), w.X[1:, -len(pool):]]
        online.reset()
        for x in stream:
            t0 = time.perf_counter()
            online.update(x)
            times.append(time.perf_counter() - t0)
        t_declare = w.t_end[online.declared_at - n_window + 1] if online.declared else np.nan
        expected = pred.loc[tid, "t_declare"]
        assert (np.isnan(t_declare) and np.isnan(expected)) or np.isclose(t_declare, expected), tid
    t = np.array(times) * 1e3
    print(f"{name} fold {args.fold}: {len(ids)} trajectories, {t.size} updates, declarations equal the run's; "
          f"per update median {np.median(t):.3f} ms (target 1 ms), p99 {np.percentile(t, 99):.3f} ms")


if __name__ == "__main__":
    main()
