"""Cost of robot variation: a small data set generated with ``variability=none`` and ``randomized``.

Each repeat generates both from scratch (fresh cache directories, alternating order) and
prints the wall times, their medians and the ratio, plus the fall fraction per fault type.

    python benchmarks/bench_variability.py [--n-per-fault 50] [--n-jobs 2] [--repeats 3] [overrides ...]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from falldet import CONF_DIR
from falldet.data.generate import generate_dataset
from falldet.data.store import read_dataset
from falldet.experiments.app.config import RunConfig, register_configs


def run_config(*overrides: str) -> RunConfig:
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        return OmegaConf.to_object(compose(config_name="config", overrides=list(overrides)))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-per-fault", type=int, default=50)
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for both runs, e.g. plant.contact=compliant")
    args = parser.parse_args(argv)
    times: dict[str, list[float]] = {"none": [], "randomized": []}
    fall = {}
    for repeat in range(args.repeats):
        order = ("none", "randomized") if repeat % 2 == 0 else ("randomized", "none")
        for kind in order:
            root = Path(tempfile.mkdtemp(prefix=f"bench_variability_{kind}_"))
            try:
                cfg = run_config(f"variability={kind}", f"dataset.n_per_fault={args.n_per_fault}",
                                 f"parallel.n_jobs={args.n_jobs}", f"dataset.root={root}", *args.overrides)
                start = time.perf_counter()
                directory = generate_dataset(cfg.scenario(), cfg.dataset, progress=False, variability=cfg.variability)
                times[kind].append(time.perf_counter() - start)
                trajectories, _ = read_dataset(directory)
                fall[kind] = trajectories.groupby("fault_type")["fell"].mean().round(2).to_dict()
            finally:
                shutil.rmtree(root, ignore_errors=True)
    print(f"{'variability':<12} {'wall times (s)':<28} {'median':>8}  fall fraction")
    for kind, values in times.items():
        print(f"{kind:<12} {', '.join(f'{v:.1f}' for v in values):<28} {statistics.median(values):>8.1f}  {fall[kind]}")
    ratio = statistics.median(times["randomized"]) / statistics.median(times["none"])
    print(f"randomized / none: {ratio:.3f}")


if __name__ == "__main__":
    main()
