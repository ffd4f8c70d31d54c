"""How blind a planar-trained detector is to a whole robot pushed from every side: its declarations on the whole
robot's bags through the planar map, by push direction, beside a detector trained on the whole robot.

Reads ``+experiment=detect`` runs of a planar model (``robot=talos``, trained with ``sensors=realistic``) on the
bags ``+experiment=export robot=talos_3d sensors=realistic ros=talos`` wrote (``--detect-runs``: their run
directories, each with ``predictions.parquet``; ``--outcomes``: the bags' ``outcomes.parquet``, which carries the
push azimuths), and a whole robot's training run on the same data set (``--whole-run``: its ``results.json``
``directions`` block, the test folds of the same trajectories). Prints one table per detector: pushes, falls,
FPR, FNR and lead per sector, planar beside whole.

Usage::

    python benchmarks/planar_on_whole_bags.py --outcomes outputs/<export run>/bags/outcomes.parquet \\
        --detect-runs outputs/<detect svm> outputs/<detect ward> --whole-run outputs/<talos_3d realistic run>
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from falldet.experiments.reports.directions import sector_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--outcomes", type=Path, required=True)
    parser.add_argument("--detect-runs", type=Path, nargs="+", required=True)
    parser.add_argument("--whole-run", type=Path, required=True)
    args = parser.parse_args()
    outcomes = pd.read_parquet(args.outcomes)
    whole = pd.DataFrame(json.loads((args.whole_run / "results.json").read_text())["directions"]["sectors"])
    no_oracle = pd.DataFrame({"trajectory_id": pd.Series(dtype=int), "lead_time": pd.Series(dtype=float)})
    columns = ["n", "n_fall", "fpr", "fnr", "lead"]
    for run in args.detect_runs:
        predictions = pd.read_parquet(run / "predictions.parquet")
        name = str(predictions["detector"].iloc[0])
        planar = sector_table(predictions, outcomes, no_oracle).set_index("sector")[columns]
        trained = whole[whole["detector"] == name].set_index("sector")[columns]
        table = planar.add_suffix(" planar").join(trained.add_suffix(" whole"), how="outer").reindex(planar.index)
        print(f"\n{name}: planar-trained through the planar map on the whole robot's bags, beside the whole robot's")
        print(table.to_string(float_format=lambda v: f"{v:.3f}"))


if __name__ == "__main__":
    main()
