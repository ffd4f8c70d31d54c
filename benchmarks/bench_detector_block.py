"""The online FallDetector block's cost inside the diagram, beside the simulation's own cost.

Fits SVM and Ward on a small abrupt data set (simulated into a temporary directory),
then simulates the same pushes without a detector and with each detector block in the
loop, and prints the median wall time per trajectory and per recorded sample and the
overhead of detection (target: at most +20 % of a trajectory's wall time).

    python benchmarks/bench_detector_block.py [--n 12] [--repeats 3]
"""

from __future__ import annotations

import argparse
import copy
import statistics
import tempfile
import time

import numpy as np

from falldet.data.draws import draw_scenario
from falldet.data.faults import DatasetConfig, FaultDraw
from falldet.data.generate import generate_dataset
from falldet.data.store import read_dataset
from falldet.experiments.runs.online import detector_block, first_sample_time
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import SVMDetector, WardEffortDetector
from falldet.learn.evaluation import prepare_windows
from falldet.learn.features import FEATURES_MAIN, compute_features
from falldet.learn.labels import window_labels
from falldet.parallel import ParallelConfig, parallel_backend
from falldet.robots.model import Robot
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=12, help="trajectories (abrupt pushes)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    robot = Robot.from_urdf()
    ecfg = EvalConfig()
    with tempfile.TemporaryDirectory() as root:
        dataset = DatasetConfig(n_per_fault=args.n, fault_types=["abrupt"], root=root)
        scenario = ScenarioConfig()
        with parallel_backend(ParallelConfig(n_jobs=2)):
            trajectories, samples = read_dataset(generate_dataset(scenario, dataset, progress=False))
    windows = prepare_windows(compute_features(samples, robot), trajectories, ecfg, feature_names=FEATURES_MAIN,
                              n_window=10)
    y = window_labels(windows, trajectories, 0.3)
    models = {"svm": SVMDetector(C=10.0).fit(windows.X, y), "ward": WardEffortDetector(n_window=10).fit(windows.X, y)}
    n_sv = len(models["svm"].pipeline_.named_steps["svc"].support_vectors_)

    draws = [FaultDraw(int(r.trajectory_id), r.fault_type, r.magnitude, r.onset, r.duration, r.prepush_magnitude)
             for r in trajectories.itertuples()]
    labels = ("none", "svm", "ward")
    walls: dict[str, list[float]] = {label: [] for label in labels}
    per_sample: dict[str, list[float]] = {label: [] for label in labels}
    for _ in range(args.repeats):
        for draw in draws:  # the three diagrams interleaved per trajectory: the machine's noise hits them alike
            cfg = draw_scenario(scenario, dataset, draw)
            for label in labels:
                block = None if label == "none" else detector_block(
                    models[label], FEATURES_MAIN, 10, robot=robot, period=cfg.sim.record_period,
                    t_start=first_sample_time(ecfg, draw.fault_type, draw.onset))
                start = time.perf_counter()
                traj = simulate(copy.deepcopy(cfg), robot, detector=block)
                wall = time.perf_counter() - start
                walls[label].append(wall)
                per_sample[label].append(wall / len(traj.samples))

    print(f"{len(draws)} abrupt trajectories of {dataset.t_final:.0f} s (or to the fall), {args.repeats} repeats; "
          f"SVM with {n_sv} support vectors, windows of 10 x {len(FEATURES_MAIN)} features")
    print(f"{'diagram':<16}{'ms / trajectory':>16}{'us / sample':>13}{'detection us / sample':>23}{'overhead':>10}")
    base = np.asarray(walls["none"])
    base_sample = np.asarray(per_sample["none"])
    for label in labels:
        wall, sample = statistics.median(walls[label]), statistics.median(per_sample[label])
        name = "simulation only" if label == "none" else f"+ {label} block"
        extra = ""
        if label != "none":
            detection = np.median(np.asarray(per_sample[label]) - base_sample) * 1e6
            extra = f"{detection:>23.0f}{np.median(np.asarray(walls[label]) / base) - 1:>+10.0%}"
        print(f"{name:<16}{wall * 1e3:>16.1f}{sample * 1e6:>13.0f}{extra}")
    print(f"medians; overhead: median of the per-trajectory ratios; target: overhead <= +20 % (numpy {np.__version__})")


if __name__ == "__main__":
    main()
