"""Online time to fall: the cost per sample of the regressor's prediction in the stream, and online = offline.

Fits the time-to-fall regressor (the ``ttf`` defaults: 300 trees of depth <= 8) and an SVM on
the falling windows of a data set (``--dataset DIR``, e.g. the paper-scale ``both`` data set
under outputs/datasets; else a small abrupt + incipient one simulated into a temporary
directory), then streams every test window's samples through ``OnlineDetector`` with and
without the regressor and prints the median time per sample of each, their difference (the
TTF's cost; target: at most 0.1 ms), the predictor alone, and the largest difference between
the streamed and the offline (``predict``) times to fall. Times are the thread's CPU time
(``time.thread_time``: what a sample costs on a core of its own, whatever else the machine
runs) and, beside them, wall time.

    python benchmarks/bench_online.py [--dataset DIR] [--n 30] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from falldet.data.faults import DatasetConfig
from falldet.data.generate import generate_dataset
from falldet.data.store import read_dataset
from falldet.learn.config import EvalConfig, TTFConfig
from falldet.learn.detectors import OnlineDetector, SVMDetector
from falldet.learn.evaluation import prepare_windows
from falldet.learn.features import FEATURES_MAIN, compute_features
from falldet.learn.labels import window_labels
from falldet.learn.metrics.ttf import make_regressor
from falldet.learn.ttf import time_to_fall, training_rows
from falldet.parallel import ParallelConfig, parallel_backend
from falldet.robots.model import Robot
from falldet.sim.config import ScenarioConfig

N_WINDOW = 10


def load(dataset: Path | None, n: int):
    if dataset is not None:
        return read_dataset(dataset)
    with tempfile.TemporaryDirectory() as root, parallel_backend(ParallelConfig(n_jobs=2)):
        cfg = DatasetConfig(n_per_fault=n, fault_types=["abrupt", "incipient"], root=root)
        return read_dataset(generate_dataset(ScenarioConfig(), cfg, progress=False))


def stream(detector: OnlineDetector, samples: list[np.ndarray]) -> tuple[float, float, list[float]]:
    """CPU and wall seconds per sample of one trajectory's samples streamed, and the streamed times to fall."""
    detector.reset()
    out = []
    cpu, wall = time.thread_time(), time.perf_counter()
    for x in samples:
        detector.update(x)
        out.append(detector.last_ttf)
    return (time.thread_time() - cpu) / len(samples), (time.perf_counter() - wall) / len(samples), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", type=Path, default=None, help="a data set directory (default: simulate one)")
    parser.add_argument("--n", type=int, default=30, help="trajectories per fault type when simulating")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    robot = Robot.from_urdf()
    trajectories, samples = load(args.dataset, args.n)
    trajectories = trajectories[trajectories["fault_type"].isin(["abrupt", "incipient"])]
    windows = prepare_windows(compute_features(samples, robot), trajectories, EvalConfig(),
                              feature_names=FEATURES_MAIN, n_window=N_WINDOW)
    ids = trajectories["trajectory_id"].to_numpy()
    train_ids, test_ids = ids[::2], ids[1::2]
    rows = training_rows(windows, trajectories, train_ids)
    start = time.perf_counter()
    regressor = make_regressor(TTFConfig(), seed=0).fit(windows.X[rows], time_to_fall(windows, trajectories)[rows])
    fit_s = time.perf_counter() - start
    train = windows.for_trajectories(train_ids)
    svm = SVMDetector(C=10.0).fit(train.X[::4], window_labels(train, trajectories, 1.0)[::4])

    test = windows.for_trajectories(test_ids[trajectories.set_index("trajectory_id").loc[test_ids, "fell"]])
    per_trajectory = []
    for tid in np.unique(test.trajectory_id):
        w = test.for_trajectories([tid])
        first = w.X[0].reshape(N_WINDOW, -1)
        per_trajectory.append((w, [*first, *w.X[1:, -len(FEATURES_MAIN):]]))
    plain = OnlineDetector(svm, N_WINDOW, len(FEATURES_MAIN))
    with_ttf = OnlineDetector(svm, N_WINDOW, len(FEATURES_MAIN), ttf=regressor)
    times = {"svm": ([], []), "svm + ttf": ([], [])}
    worst = 0.0
    for _ in range(args.repeats):
        for w, feed in per_trajectory:  # interleaved: the machine's noise hits both alike
            for name, detector in (("svm", plain), ("svm + ttf", with_ttf)):
                cpu, wall, streamed = stream(detector, feed)
                times[name][0].append(cpu)
                times[name][1].append(wall)
            worst = max(worst, float(np.abs(np.asarray(streamed[N_WINDOW - 1:]) - regressor.predict(w.X)).max()))
    predictor = regressor.online_predictor()
    sample_windows = test.X[:2000].reshape(-1, N_WINDOW, len(FEATURES_MAIN))
    start = time.thread_time()
    for x in sample_windows:
        predictor(x)
    alone = (time.thread_time() - start) / len(sample_windows)

    n_nodes = sum(len(p[0].nodes) for p in regressor.model_._predictors)
    print(f"regressor: {regressor.n_iter_} trees, {n_nodes} nodes, fitted on {int(rows.sum())} windows in "
          f"{fit_s:.1f} s; {len(per_trajectory)} falling test trajectories, {args.repeats} repeats")
    cpu = {k: statistics.median(v[0]) * 1e6 for k, v in times.items()}
    wall = {k: statistics.median(v[1]) * 1e6 for k, v in times.items()}
    for name in times:
        print(f"{name:<12}{cpu[name]:>9.1f} us CPU / sample{wall[name]:>10.1f} us wall")
    print(f"TTF in the stream: {cpu['svm + ttf'] - cpu['svm']:.1f} us CPU / sample (target <= 100), "
          f"{wall['svm + ttf'] - wall['svm']:.1f} us wall; the predictor alone {alone * 1e6:.1f} us CPU / window")
    print(f"online = offline: largest |streamed - predict| = {worst:.2e} s")


if __name__ == "__main__":
    main()
