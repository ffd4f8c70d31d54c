"""The CNN's two trainers on a whole robot's raw signals: numpy's hand-written backward pass against JAX + optax.

Reads a whole robot's data set (``--dataset DIR``: a ``robot=g1_3d`` or ``talos_3d`` data set under
``outputs/datasets``, with ``sensors=realistic`` for the measured channels), makes the raw-signal windows the
study makes (its selection, 10 samples, every second window as the TLT search fits), labels them at one
training lead time, and fits :class:`~falldet.learn.detectors.CNNDetector` with each backend on the same windows
``--repeats`` times (same seed). Prints per backend the median fit time, the ratio, and the accuracy and the
logistic loss on the windows of held-out trajectories (a fifth of them), so that "as fast and as accurate" can be
read off one table.

Usage::

    python benchmarks/bench_cnn_backends.py --dataset outputs/datasets/<key> --sensing realistic
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.data.store import read_dataset
from falldet.learn.config import EvalConfig
from falldet.learn.detectors.cnn import CNNDetector
from falldet.learn.evaluation import prepare_windows
from falldet.learn.labels import window_labels
from falldet.learn.signals import whole_signal_columns
from falldet.learn.windows import thin_windows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", type=Path, required=True)
    parser.add_argument("--sensing", default="ideal", choices=["ideal", "realistic"])
    parser.add_argument("--tlt", type=float, default=1.0, help="training lead time of the labels (s)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--epochs", type=int, default=20)
    args = parser.parse_args()
    trajectories, samples = read_dataset(args.dataset)
    names = whole_signal_columns(list(samples.columns), args.sensing)
    windows = thin_windows(prepare_windows(samples[["trajectory_id", "t", *names]], trajectories, EvalConfig(),
                                           feature_names=names, n_window=10), 2)
    ids = trajectories["trajectory_id"].to_numpy()
    held_out = np.isin(windows.trajectory_id, ids[::5])
    y = window_labels(windows, trajectories, args.tlt)
    X = windows.X
    print(f"{args.dataset.name}: {len(trajectories)} trajectories, {len(names)} {args.sensing} channels, "
          f"{(~held_out).sum()} training and {held_out.sum()} held-out windows, TLT {args.tlt} s")
    rows = []
    for backend in ("numpy", "jax"):
        times, model = [], None
        for _ in range(args.repeats):
            start = time.perf_counter()
            model = CNNDetector(10, backend=backend, n_epochs=args.epochs, random_state=0).fit(X[~held_out],
                                                                                             y[~held_out])
            times.append(time.perf_counter() - start)
        z = model.decision_function(X[held_out])
        truth = np.where(y[held_out] == model.classes_[1], 1.0, -1.0)
        rows.append({"backend": backend, "median fit (s)": float(np.median(times)),
                     "fits (s)": " ".join(f"{t:.1f}" for t in times),
                     "held-out accuracy": float(((z > 0) == (truth > 0)).mean()),
                     "held-out logistic loss": float(np.logaddexp(0.0, -truth * z).mean()),
                     "final training loss": model.loss_curve_[-1]})
    table = pd.DataFrame(rows).set_index("backend")
    table["fit time / jax"] = table["median fit (s)"] / table.loc["jax", "median fit (s)"]
    print(table.to_string(float_format=lambda v: f"{v:.4f}"))


if __name__ == "__main__":
    main()
