"""How the time-to-fall regressor was chosen: model families and clip horizons on one fold's validation falls.

On fold 1 of the ``both`` folds (the pipeline's split), fits each candidate on the falling
*training* trajectories' windows from the onset on (targets clipped at the horizon) and scores
the falling *validation* trajectories (never the test set): the mean and largest absolute error
where the detectors declare (actual time to fall in [1.0, 2.0] s, per fault type), the fit's CPU
time, and one window's prediction time. Then the chosen family at several horizons.

    python benchmarks/bench_ttf_models.py DATASET_DIR [--horizons 1.5 2 2.5 3 4] [--horizons-only]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from sklearn.linear_model import Ridge
from sklearn.neighbors import KNeighborsRegressor
from sklearn.neural_network import MLPRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from falldet.data.store import read_dataset
from falldet.learn.config import EvalConfig
from falldet.learn.estimation import estimate_states
from falldet.learn.evaluation import prepare_windows
from falldet.learn.features import FEATURES_MAIN, compute_features
from falldet.learn.model_selection.splits import split_folds
from falldet.learn.ttf import TimeToFallRegressor, time_to_fall, training_rows
from falldet.robots.model import Robot
from falldet.schema import MEASURED_COLUMNS

BAND = (1.0, 2.0)


def candidates(horizon: float) -> dict:
    return {
        "gradient boosting (chosen)": TimeToFallRegressor(horizon),
        "k-NN (k=5, distance, standardised)": make_pipeline(StandardScaler(),
                                                            KNeighborsRegressor(5, weights="distance")),
        "ridge (standardised)": make_pipeline(StandardScaler(), Ridge(alpha=1.0)),
        "MLP 64-64 (standardised)": make_pipeline(StandardScaler(), MLPRegressor(hidden_layer_sizes=(64, 64),
                                                                                 max_iter=300, random_state=0)),
    }


def score(model, X, y, Xv, yv, kind, horizon) -> str:
    start = time.process_time()
    model.fit(X, np.minimum(y, horizon))
    fit = time.process_time() - start
    pred = np.clip(model.predict(Xv), 0.0, horizon)
    one = Xv[:1]
    start = time.perf_counter()
    for _ in range(50):
        model.predict(one)
    per_call = (time.perf_counter() - start) / 50
    band = (yv >= BAND[0]) & (yv <= BAND[1])
    cells = []
    for name in ("abrupt", "incipient"):
        err = np.abs(pred - yv)[band & (kind == name)]
        cells.append(f"{err.mean():.4f} / {err.max():.3f}")
    return " | ".join(cells) + f" | {fit:.1f} | {per_call * 1e3:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--horizons", type=float, nargs="+", default=[1.5, 2.0, 2.5, 3.0, 4.0])
    parser.add_argument("--horizons-only", action="store_true", help="skip the other families (the horizon rows only)")
    args = parser.parse_args()
    robot = Robot.from_urdf()
    trajectories, samples = read_dataset(args.dataset)
    trajectories = trajectories[trajectories["fault_type"].isin(["abrupt", "incipient"])].reset_index(drop=True)
    if all(c in samples.columns for c in MEASURED_COLUMNS):
        samples = estimate_states(samples, robot)
    ecfg = EvalConfig()
    windows = prepare_windows(compute_features(samples, robot), trajectories, ecfg, feature_names=FEATURES_MAIN,
                              n_window=10)
    split = split_folds(trajectories, ecfg.n_folds, val_fraction=ecfg.val_fraction, seed=ecfg.seed)[0]
    ttf = time_to_fall(windows, trajectories)
    train, val = training_rows(windows, trajectories, split.train), training_rows(windows, trajectories, split.val)
    kind = trajectories.set_index("trajectory_id")["fault_type"].reindex(windows.trajectory_id[val]).to_numpy()
    X, y, Xv, yv = windows.X[train], ttf[train], windows.X[val], ttf[val]
    print(f"fold 1: {train.sum()} training windows, {val.sum()} validation windows; error where the actual time to "
          f"fall is in [{BAND[0]}, {BAND[1]}] s")
    print("| model | abrupt MAE / max (s) | incipient MAE / max (s) | fit CPU (s) | predict one window (ms) |")
    print("|---|---|---|---|---|")
    for name, model in ({} if args.horizons_only else candidates(2.5)).items():
        print(f"| {name}, horizon 2.5 s | {score(model, X, y, Xv, yv, kind, 2.5)} |", flush=True)
    for horizon in args.horizons:
        print(f"| gradient boosting, horizon {horizon} s | "
              f"{score(TimeToFallRegressor(horizon), X, y, Xv, yv, kind, horizon)} |", flush=True)


if __name__ == "__main__":
    main()
