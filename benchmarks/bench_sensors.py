"""What realistic sensing costs: simulation CPU time per data set trajectory, ideal against realistic sensors.

Simulates the same data set trajectories (every k-th of the paper-scale data set, with their
drawn pushes and sensor seeds) one after the other with ``sensors=ideal`` and with
``sensors=realistic`` at several sensor periods, interleaved and repeated, and prints the
median CPU time (``time.process_time``: less sensitive than wall time to other processes on a
shared machine) per configuration and its ratio to ideal; then the state estimation's time
per trajectory.

    python benchmarks/bench_sensors.py [--trajectories 24] [--repeats 3] [--periods 0.03 0.015 0.01]
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import pandas as pd
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from falldet import CONF_DIR
from falldet.data.draws import draw_scenario
from falldet.data.faults import sample_faults
from falldet.experiments.app.config import register_configs
from falldet.learn.estimation import estimate_states
from falldet.robots.model import Robot
from falldet.sim.scenario import simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectories", type=int, default=24)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--periods", type=float, nargs="+", default=[0.03, 0.015, 0.01])
    args = parser.parse_args()
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = OmegaConf.to_object(compose("config", overrides=["+experiment=dataset", "sensors=realistic"]))
    scenario, dataset = cfg.scenario(), cfg.dataset
    draws = sample_faults(dataset)
    draws = draws[:: max(1, len(draws) // args.trajectories)][: args.trajectories]
    robot = Robot.from_urdf()
    configs = [("ideal", None)] + [("realistic", p) for p in args.periods]
    totals: dict[tuple[str, float | None], list[float]] = {c: [] for c in configs}
    realistic_samples = []
    for repeat in range(args.repeats):
        for kind, period in configs:
            spent = 0.0
            for draw in draws:
                one = draw_scenario(scenario, dataset, draw)
                one.sensors = copy.deepcopy(one.sensors)
                one.sensors.kind = kind
                if period is not None:
                    one.sensors.period = period
                start = time.process_time()
                trajectory = simulate(one, robot)
                spent += time.process_time() - start
                if repeat == 0 and kind == "realistic" and period == args.periods[0]:
                    realistic_samples.append(trajectory.samples.assign(trajectory_id=draw.trajectory_id))
            totals[(kind, period)].append(spent / len(draws))
    base = statistics.median(totals[configs[0]])
    print(f"{len(draws)} data set trajectories (t_final {dataset.t_final} s), {args.repeats} repeats, CPU time")
    print(f"{'sensors':<24} {'median per trajectory (ms)':>28} {'vs ideal':>10}")
    for (kind, period), values in totals.items():
        label = kind if period is None else f"{kind}, period {period:g} s"
        median = statistics.median(values)
        print(f"{label:<24} {1e3 * median:>28.1f} {median / base - 1:>+10.1%}")
    samples = pd.concat(realistic_samples, ignore_index=True)
    start = time.process_time()
    estimate_states(samples, robot)
    spent = time.process_time() - start
    print(f"state estimation: {1e3 * spent / len(draws):.1f} ms per trajectory ({len(samples)} samples)")


if __name__ == "__main__":
    main()
