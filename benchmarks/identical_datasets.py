"""Every packaged robot's default data set, made again by this checkout, against a reference made by older code.

    python benchmarks/identical_datasets.py --ref REF [--root outputs/identical/datasets] [--runs outputs/identical]
                                            [--robots biped4 talos g1 icub romeo]

The reference folder REF holds, made by the older code, ``dataset_<robot>.log`` (the output of
``python -m falldet.run +experiment=dataset robot=<robot>``, its last line
``dataset: PATH``, the old key being PATH's name) and ``datasets/<old key>/``. For each robot, one after
another (each run uses the parallel back end's default workers), this runs
``python -m falldet.run +experiment=dataset robot=<robot> dataset.root=ROOT hydra.run.dir=RUNS/ds_run_<robot>``
(a cached data set is found, not simulated again), reads the new key from its ``dataset:`` line, and compares
the two data sets: :func:`compare_datasets.compare` (outcome, t_fall and heel/toe-lift changes, as
``benchmarks/compare_datasets.py OLD NEW`` reports them) and ``pandas.testing.assert_frame_equal`` with
``check_exact=True`` on ``trajectories.parquet`` and ``samples.parquet``. Prints one table row per robot and
exits 1 if any data set differs. A new key with identical data is the expected result of a change to the key
alone (``falldet/data/key.py``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pandas as pd
from compare_datasets import COMPARED, compare

from falldet.data.store import read_table
from falldet.schema import SAMPLES_COLUMNS, TRAJECTORY_COLUMNS

ROBOTS = ("biped4", "talos", "g1", "icub", "romeo")


def dataset_line(text: str, source: str) -> Path:
    """The data set directory of a ``+experiment=dataset`` run's output (its last ``dataset: PATH`` line)."""
    lines = [line for line in text.splitlines() if line.startswith("dataset: ")]
    if not lines:
        raise SystemExit(f"no 'dataset: PATH' line in {source}")
    return Path(lines[-1].removeprefix("dataset: ").strip())


def regenerate(robot: str, root: Path, runs: Path) -> Path:
    """Run the dataset job for ``robot`` with this checkout; the data set directory it reports."""
    command = [sys.executable, "-m", "falldet.run", "+experiment=dataset", f"robot={robot}",
               f"dataset.root={root}", f"hydra.run.dir={runs / f'ds_run_{robot}'}"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr[-3000:]}")
    return dataset_line(done.stdout, " ".join(command))


def frames_equal(old: pd.DataFrame, new: pd.DataFrame) -> str:
    """"yes" when the tables are equal exactly (values, dtypes, column order), else the first difference."""
    try:
        pd.testing.assert_frame_equal(old, new, check_exact=True)
    except AssertionError as exc:
        return "NO: " + " ".join(str(exc).split())[:150]
    return "yes"


def check_robot(robot: str, ref: Path, root: Path, runs: Path) -> tuple[list[str], bool]:
    """One table row (robot, keys, comparisons) and whether the two data sets are identical."""
    old_dir = ref / "datasets" / dataset_line((ref / f"dataset_{robot}.log").read_text(), f"dataset_{robot}.log").name
    new_dir = regenerate(robot, root, runs)
    tables = {}
    for name, columns in (("trajectories", TRAJECTORY_COLUMNS), ("samples", SAMPLES_COLUMNS)):
        tables[name] = [read_table(d / f"{name}.parquet", columns) for d in (old_dir, new_dir)]
    old, new = (t[list(COMPARED)] for t in tables["trajectories"])
    changes = len(compare(old, new, 1e-3))
    equal = [frames_equal(*tables[name]) for name in ("trajectories", "samples")]
    row = [robot, old_dir.name, new_dir.name, f"{len(old)}: {changes} changed", *equal]
    return row, changes == 0 and all(e == "yes" for e in equal)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ref", type=Path, required=True, help="the reference folder")
    parser.add_argument("--root", type=Path, default=Path("outputs/identical/datasets"),
                        help="dataset.root of the new data sets")
    parser.add_argument("--runs", type=Path, default=Path("outputs/identical"), help="where the runs' folders go")
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS))
    args = parser.parse_args(argv)
    header = ["robot", "old key", "new key", "compare_datasets", "trajectories equal", "samples equal"]
    rows, ok = [], True
    for robot in args.robots:
        row, same = check_robot(robot, args.ref, args.root, args.runs)
        rows.append(row)
        ok = ok and same
        print(" | ".join(row), file=sys.stderr, flush=True)  # progress: each robot takes a minute or two
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    print()
    for i, row in enumerate([header, *rows]):
        print(" | ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
        if i == 0:
            print("-|-".join("-" * w for w in widths))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
