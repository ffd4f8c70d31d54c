"""How early do a data set's falls part from its safe trajectories? A foot-pitch bound in hindsight.

    python benchmarks/pitch_bound.py DATASET_DIR [DATASET_DIR ...]

For each fault type: the largest foot pitch (towards the falls' side) that any safe trajectory reaches after
its push, and for each fall the first instant after the push at which its foot pitches beyond it. A detector
that fires there has no false alarm on this data set and misses no fall; its lead (``t_fall`` minus that
instant) is the lead a single foot-pitch threshold could have, chosen in hindsight on the whole data set (no
folds, no causality bound). Printed beside the oracle (``t_fall`` minus the onset), it says how much of a
robot's fall is indistinguishable, by its foot's pitch, from a push it survives.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.data.store import read_dataset


def pitch_bound(trajectories: pd.DataFrame, samples: pd.DataFrame) -> pd.DataFrame:
    """One row per fault type: safe pitch bound, mean lead at it, mean oracle lead and their ratio."""
    rows = []
    for fault_type, group in trajectories.groupby("fault_type", sort=True):
        falls = group[group["fell"].astype(bool)]
        if falls.empty or len(falls) == len(group):
            continue
        after = samples.merge(group[["trajectory_id", "onset", "fell"]], on="trajectory_id")
        after = after[after["t"] >= after["onset"]]
        side = np.sign(after[after["fell"]].groupby("trajectory_id")["foot_angle"].last().median())
        pitch = side * after["foot_angle"]
        bound = float(pitch[~after["fell"].astype(bool)].max())
        beyond = after[after["fell"].astype(bool) & (pitch > bound)].groupby("trajectory_id")["t"].min()
        falls = falls.set_index("trajectory_id")
        lead = falls["t_fall"] - beyond.reindex(falls.index)
        oracle = falls["t_fall"] - falls["onset"]
        rows.append({"fault_type": fault_type, "falls": len(falls), "safe_pitch_bound_rad": bound,
                     "lead_s": float(lead.mean()), "oracle_s": float(oracle.mean()),
                     "of_oracle": float(lead.mean() / oracle.mean())})
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("datasets", nargs="+", type=Path, help="data set directories (dataset.root/KEY)")
    args = parser.parse_args(argv)
    for directory in args.datasets:
        trajectories, samples = read_dataset(directory)
        print(f"{directory}")
        print(pitch_bound(trajectories, samples).to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
