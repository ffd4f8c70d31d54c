"""Generation of the paper-scale data set (400 abrupt + 400 incipient) from scratch, per contact model.

For each ``--contact`` (rigid, compliant or both, in one run) prints wall time, the wall time
scaled to the paper's 800 trajectories, the median time of one trajectory (a sequential
sample), and the peak resident memory of this process and its workers together (sampled from
/proc), with the load average before and after. The compliant set defaults to a quarter of
the size (``--compliant-n-per-fault``).

    python benchmarks/bench_dataset.py [--contact rigid compliant] [--n-per-fault 400]
        [--compliant-n-per-fault 100] [--n-jobs 2] [--keep DIR]
"""

from __future__ import annotations

import argparse
import copy
import os
import shutil
import statistics
import tempfile
import threading
import time
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from falldet import CONF_DIR
from falldet.data.faults import sample_faults
from falldet.data.generate import generate_dataset
from falldet.data.store import read_dataset
from falldet.experiments.app.config import register_configs
from falldet.parallel import parallel_backend
from falldet.sim.scenario import simulate


def tree_rss_bytes(root_pid: int) -> int:
    """Resident memory of a process and all its descendants."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                parts = f.read().rsplit(")", 1)[1].split()
            ppid, pages = int(parts[1]), int(parts[21])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(entry))
        rss[int(entry)] = pages * os.sysconf("SC_PAGE_SIZE")
    total, stack = 0, [root_pid]
    while stack:
        pid = stack.pop()
        total += rss.get(pid, 0)
        stack.extend(children.get(pid, []))
    return total


def bench(contact: str, n_per_fault: int, n_jobs: int, keep: Path | None) -> None:
    """Generate one data set in a temporary cache root and print its table."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = OmegaConf.to_object(compose("config", overrides=[
            "+experiment=dataset", f"dataset.n_per_fault={n_per_fault}", f"parallel.n_jobs={n_jobs}",
            f"plant.contact={contact}"]))
    scenario = cfg.scenario()
    dataset = cfg.dataset
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        dataset.root = tmp
        peak, stop = [0], threading.Event()

        def sample() -> None:
            while not stop.is_set():
                peak[0] = max(peak[0], tree_rss_bytes(os.getpid()))
                time.sleep(0.1)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        start = time.perf_counter()
        with parallel_backend(cfg.parallel):  # the job's back end, as `python -m falldet.run` enters it
            directory = generate_dataset(scenario, dataset, progress=False)
        wall = time.perf_counter() - start
        stop.set()
        sampler.join()
        trajectories, samples = read_dataset(directory)
        report = (directory / "report.txt").read_text()
        if keep:
            shutil.copytree(directory, keep / directory.name, dirs_exist_ok=True)
    per_trajectory = []
    for draw in sample_faults(dataset)[:: max(1, len(trajectories) // 16)]:
        cfg1 = copy.deepcopy(scenario)
        cfg1.fault.type, cfg1.fault.magnitude, cfg1.fault.onset = draw.fault_type, draw.magnitude, draw.onset
        cfg1.fault.duration, cfg1.prepush.magnitude, cfg1.sim.t_final = draw.duration, draw.prepush_magnitude, 8.0
        t0 = time.perf_counter()
        simulate(cfg1)
        per_trajectory.append(time.perf_counter() - t0)
    load_after = os.getloadavg()[0]
    n = len(trajectories)
    target = "<= 40" if contact == "rigid" else "<= 240"
    print(f"{contact} data set: {n} trajectories, {len(samples)} samples, n_jobs={n_jobs}; load average "
          f"{load_before:.1f} before, {load_after:.1f} after ({os.cpu_count()} cores)")
    print(f"{'measure':<34} {'value':>10} {'target':>10}")
    print(f"{'wall time (s)':<34} {wall:10.1f} {'':>10}")
    print(f"{'wall time scaled to 800 (s)':<34} {wall * 800 / n:10.1f} {target:>10}")
    print(f"{'median one trajectory (s)':<34} {statistics.median(per_trajectory):10.3f} {'':>10}")
    print(f"{'peak memory, all processes (GiB)':<34} {peak[0] / 2**30:10.2f} {'<= 2':>10}")
    print(report, end="")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contact", nargs="+", choices=("rigid", "compliant"), default=["rigid"])
    parser.add_argument("--n-per-fault", type=int, default=400)
    parser.add_argument("--compliant-n-per-fault", type=int, default=100)
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--keep", type=Path, default=None, help="copy the data set into this cache root")
    args = parser.parse_args()
    register_configs()
    for contact in args.contact:
        n_per_fault = args.n_per_fault if contact == "rigid" else args.compliant_n_per_fault
        bench(contact, n_per_fault, args.n_jobs, args.keep)


if __name__ == "__main__":
    main()
