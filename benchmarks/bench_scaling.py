"""Scaling: data generation throughput per back end and worker count, peak memory of an N + N data set,
and a projection of a cluster run.

    python benchmarks/bench_scaling.py                      # 100 trajectories per throughput point, N = 500
    python benchmarks/bench_scaling.py --n 4000             # the issue's 4000 + 4000 memory figure (~10 min)
    python benchmarks/bench_scaling.py --skip-throughput --n 4000

Throughput: the same small data set (``--n-small`` per fault type, abrupt + incipient,
the 8 s horizon) generated from scratch under loky and Dask with 1 and 2 workers;
``enter`` is the back end's start (a Dask LocalCluster), ``generate`` the simulation and
the final files. Memory: each phase runs in a fresh process and reports its peak RSS
(``resource.getrusage``: the process itself and its largest reaped child, the workers)
- ``generate`` (N + N trajectories on 2 loky workers, the final Parquet streamed from
the chunks), ``load`` (``read_dataset``), ``load + features`` (``read_dataset`` then
``compute_features``, what every experiment starts with). The projection divides the
measured cost per trajectory and core by K machines x c cores.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def peak_rss_gib() -> dict[str, float]:
    """Peak RSS (GiB) of this process and of its largest reaped child (Linux reports KiB)."""
    to_gib = 1024.0 ** -2
    return {"self": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * to_gib,
            "children": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * to_gib}


def phase(name: str, root: str, n: int) -> None:
    """One memory phase in this (fresh) process; prints a JSON line."""
    from falldet.data.faults import DatasetConfig
    from falldet.data.generate import generate_dataset
    from falldet.data.store import read_dataset
    from falldet.parallel import ParallelConfig, parallel_backend
    from falldet.sim.config import ScenarioConfig

    dataset = DatasetConfig(n_per_fault=n, root=root)
    start = time.perf_counter()
    out: dict[str, object] = {"phase": name}
    if name == "generate":
        with parallel_backend(ParallelConfig(n_jobs=2)):
            directory = generate_dataset(ScenarioConfig(), dataset, progress=False)
        from joblib.externals.loky import get_reusable_executor

        get_reusable_executor().shutdown(wait=True)  # reap the workers so RUSAGE_CHILDREN counts them
        out["directory"] = str(directory)
    else:
        directory = next(p for p in Path(root).iterdir() if (p / "samples.parquet").exists())
        trajectories, samples = read_dataset(directory)
        out["rows"] = len(samples)
        out["samples_gib"] = samples.memory_usage(deep=True).sum() / 1024 ** 3
        if name == "features":
            from falldet.learn.features import compute_features
            from falldet.robots.model import Robot

            features = compute_features(samples, Robot.from_urdf())
            out["features_gib"] = features.memory_usage(deep=True).sum() / 1024 ** 3
    out["seconds"] = time.perf_counter() - start
    out.update(peak_rss_gib())
    print(json.dumps(out))


def run_phase(name: str, root: str, n: int) -> dict:
    result = subprocess.run([sys.executable, __file__, "--phase", name, "--root", root, "--n", str(n)],
                            capture_output=True, text=True, check=True)
    return json.loads(result.stdout.strip().splitlines()[-1])


def throughput(n_small: int, repeats: int) -> list[dict]:
    from falldet.data.faults import DatasetConfig
    from falldet.data.generate import generate_dataset
    from falldet.parallel import ParallelConfig, parallel_backend
    from falldet.sim.config import ScenarioConfig

    rows = []
    for backend in ("loky", "dask"):
        for workers in (1, 2):
            enter, generate = [], []
            for _ in range(repeats):
                with tempfile.TemporaryDirectory() as root:
                    dataset = DatasetConfig(n_per_fault=n_small, chunk_size=5, root=root)
                    t0 = time.perf_counter()
                    with parallel_backend(ParallelConfig(backend=backend, n_jobs=workers)):
                        t1 = time.perf_counter()
                        generate_dataset(ScenarioConfig(), dataset, progress=False)
                        t2 = time.perf_counter()
                enter.append(t1 - t0)
                generate.append(t2 - t1)
            n, t = 2 * n_small, statistics.median(generate)
            rows.append({"backend": backend, "workers": workers, "trajectories": n,
                         "enter_s": statistics.median(enter), "generate_s": t, "traj_per_s": n / t,
                         "core_s_per_traj": workers * t / n})
            r = rows[-1]
            print(f"{backend:<6}{workers:>8}{n:>8}{r['enter_s']:>10.2f}{r['generate_s']:>12.2f}"
                  f"{r['traj_per_s']:>10.2f}{r['core_s_per_traj']:>12.3f}", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-small", type=int, default=50, help="trajectories per fault type, throughput points")
    parser.add_argument("--repeats", type=int, default=3, help="runs per throughput point (median reported)")
    parser.add_argument("--n", type=int, default=500, help="trajectories per fault type of the memory data set")
    parser.add_argument("--skip-throughput", action="store_true")
    parser.add_argument("--skip-memory", action="store_true")
    parser.add_argument("--phase", choices=["generate", "load", "features"], help=argparse.SUPPRESS)
    parser.add_argument("--root", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.phase:
        phase(args.phase, args.root, args.n)
        return
    cost = None
    if not args.skip_throughput:
        print(f"## data generation throughput ({2 * args.n_small} trajectories, 8 s horizon, median of "
              f"{args.repeats})\n")
        print(f"{'backend':<6}{'workers':>8}{'traj':>8}{'enter s':>10}{'generate s':>12}{'traj/s':>10}"
              f"{'core s/traj':>12}")
        rows = throughput(args.n_small, args.repeats)
        cost = min(r["core_s_per_traj"] for r in rows if r["workers"] == 2)
    if not args.skip_memory:
        print(f"\n## peak RSS, {args.n} + {args.n} trajectories (each phase a fresh process)\n")
        print(f"{'phase':<18}{'seconds':>9}{'self GiB':>10}{'worker GiB':>12}{'table GiB':>11}{'rows':>10}")
        with tempfile.TemporaryDirectory() as root:
            for name, label in (("generate", "generate (2 loky)"), ("load", "load"), ("features", "load + features")):
                r = run_phase(name, root, args.n)
                table = r.get("features_gib", r.get("samples_gib", float("nan")))
                print(f"{label:<18}{r['seconds']:>9.1f}{r['self']:>10.2f}{r['children']:>12.2f}{table:>11.2f}"
                      f"{r.get('rows', ''):>10}", flush=True)
                if name == "generate":  # the larger run's figure is the better estimate
                    cost = 2 * r["seconds"] / (2 * args.n)
    if cost is not None:
        print(f"\n## projection: {cost:.3f} core-seconds per trajectory (measured above on 2 workers; "
              "startup, loading and learning not included)\n")
        print(f"{'trajectories':>12}{'machines':>10}{'cores each':>12}{'minutes':>10}")
        for total in (8000, 80000):
            for machines, cores in ((1, 2), (1, 32), (4, 32), (16, 32)):
                print(f"{total:>12}{machines:>10}{cores:>12}{total * cost / (machines * cores) / 60:>10.2f}")


if __name__ == "__main__":
    main()
