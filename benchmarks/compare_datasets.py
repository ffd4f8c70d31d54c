"""Compare two data sets trajectory by trajectory: outcome changes and fall-time shifts.

    python benchmarks/compare_datasets.py OLD_DIR NEW_DIR [--tol 1e-3]

Either directory may also be a log folder with its outcomes table (``outcomes.parquet``, e.g.
``+experiment=mujoco_logs``'s ``logs/``), to compare MuJoCo's outcomes with falldet's on the same draws.

Prints how many trajectories changed their outcome (fell / not) or their t_fall by more
than ``--tol`` seconds, and lists them with their push, so a physics change to the
simulator can be reported against the data set it replaces.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.data.store import read_table

#: The columns compared: the ones every data set has had, so a data set from before a schema extension still reads.
COMPARED: tuple[str, ...] = ("trajectory_id", "fault_type", "magnitude", "onset", "prepush_magnitude", "fell",
                             "t_fall", "heel_lift", "toe_lift")


def compare(old: pd.DataFrame, new: pd.DataFrame, tol: float) -> pd.DataFrame:
    """One row per trajectory whose outcome, heel/toe lift or t_fall (beyond ``tol`` s) differs."""
    keys = ["trajectory_id", "fault_type", "magnitude", "onset", "prepush_magnitude"]
    merged = old.merge(new, on="trajectory_id", suffixes=("_old", "_new"), validate="one_to_one")
    for key in keys[1:]:
        if not np.array_equal(merged[f"{key}_old"].to_numpy(), merged[f"{key}_new"].to_numpy()):
            raise SystemExit(f"the two data sets draw different pushes ({key} differs): not comparable")
    fell_changed = merged["fell_old"] != merged["fell_new"]
    both_fell = merged["fell_old"] & merged["fell_new"]
    shift = (merged["t_fall_new"] - merged["t_fall_old"]).where(both_fell)
    lift_changed = (merged["heel_lift_old"] != merged["heel_lift_new"]) | (
        merged["toe_lift_old"] != merged["toe_lift_new"])
    changed = fell_changed | (shift.abs() > tol) | lift_changed
    out = merged.loc[changed, ["trajectory_id", "fault_type_old", "magnitude_old", "onset_old",
                               "prepush_magnitude_old", "fell_old", "fell_new", "t_fall_old", "t_fall_new",
                               "heel_lift_old", "heel_lift_new", "toe_lift_old", "toe_lift_new"]]
    out = out.rename(columns=lambda c: c.removesuffix("_old") if c in {f"{k}_old" for k in keys} else c)
    return out.assign(t_fall_shift=shift[changed])


def outcomes_file(directory: Path) -> Path:
    """A data set's trajectories table, or a log folder's outcomes table."""
    logs = directory / "outcomes.parquet"
    return logs if logs.is_file() else directory / "trajectories.parquet"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--tol", type=float, default=1e-3, help="t_fall tolerance (s)")
    args = parser.parse_args(argv)
    old, new = (read_table(outcomes_file(d), COMPARED)[list(COMPARED)] for d in (args.old, args.new))
    diff = compare(old, new, args.tol)
    n = len(old)
    outcome = int((diff["fell_old"] != diff["fell_new"]).sum())
    shifted = int((diff["t_fall_shift"].abs() > args.tol).sum())
    lift_changed = (diff["heel_lift_old"] != diff["heel_lift_new"]) | (diff["toe_lift_old"] != diff["toe_lift_new"])
    lift = int(lift_changed.sum())
    print(f"{n} trajectories: {outcome} changed outcome, {shifted} shifted t_fall by more than {args.tol * 1e3:g} ms, "
          f"{lift} changed heel/toe lift")
    both = old.merge(new, on="trajectory_id", suffixes=("_old", "_new"))
    fell = both["fell_old"] & both["fell_new"]
    d = (both["t_fall_new"] - both["t_fall_old"])[fell].abs()
    if len(d):
        print(f"|t_fall shift| over {len(d)} falls in both: median {d.median() * 1e3:.3f} ms, "
              f"max {d.max() * 1e3:.3f} ms")
    if len(diff):
        with pd.option_context("display.width", 200, "display.max_rows", 200):
            print(diff.to_string(index=False, float_format=lambda v: f"{v:.4f}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
