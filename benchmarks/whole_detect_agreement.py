"""Does ``+experiment=detect`` on a whole robot's bags reproduce the model's own evaluation? A table per detector and
fold: the windows of the fold's test trajectories found in detect's declarations, the largest difference of their
decision values from the training run's ``decisions.parquet``, and the trajectories whose declaration time differs
by more than 1e-9 s from its ``predictions.parquet``.

``--run``: the training run (``+experiment=both robot=talos_3d sensors=realistic``); ``--detect-runs``: the
``+experiment=detect`` run directories of its models on the bags ``+experiment=export`` wrote from the same data set
(each one detector and fold, read from its results.json).

Usage::

    python benchmarks/whole_detect_agreement.py --run outputs/<training run> --detect-runs outputs/<detect>...
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd


def agreement(run: Path, detect_run: Path) -> dict[str, object]:
    """One detect run against its model's own evaluation in the training run."""
    results = json.loads((detect_run / "results.json").read_text())
    detector, fold = results["detector"], int(results["fold"])
    own = pd.read_parquet(run / "decisions.parquet")
    own = own[(own["detector"] == detector) & (own["fold"] == fold)]
    logs = pd.read_parquet(detect_run / "declarations.parquet")
    key = logs.assign(t_end=logs["t"].round(6))[["trajectory_id", "t_end", "decision"]]
    pairs = own.assign(t_end=own["t_end"].round(6)).merge(key, on=["trajectory_id", "t_end"], suffixes=("", "_logs"))
    predictions = pd.read_parquet(run / "predictions.parquet")
    predictions = predictions[(predictions["detector"] == detector) & (predictions["fold"] == fold)]
    declared = logs.groupby("trajectory_id")["t_declare"].first().reindex(predictions["trajectory_id"]).to_numpy()
    expected = predictions["t_declare"].to_numpy()
    differ = ~(np.isclose(declared, expected, rtol=0, atol=1e-9) | (np.isnan(declared) & np.isnan(expected)))
    return {"detector": detector, "fold": fold, "test trajectories": len(predictions), "windows": len(own),
            "found": len(pairs), "max |decision diff|": float(np.abs(pairs["decision_logs"] - pairs["decision"]).max()),
            "declarations differing": int(differ.sum()), "detect s": float(results["timings"]["total"])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--detect-runs", type=Path, nargs="+", required=True)
    args = parser.parse_args()
    unfinished = [str(r) for r in args.detect_runs if not (r / "results.json").is_file()]
    if unfinished:
        parser.error(f"no results.json in {unfinished[:3]}: not finished +experiment=detect runs")
    table = pd.DataFrame([agreement(args.run, d) for d in args.detect_runs]).sort_values(["detector", "fold"])
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))


if __name__ == "__main__":
    main()
