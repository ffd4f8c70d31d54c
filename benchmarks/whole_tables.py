"""The study by push direction of a whole robot's runs on one data set, merged: the tables of docs/robots3d.md and
one polar figure with every detector.

Reads run directories of ``+experiment=both robot=g1_3d|talos_3d`` (``--runs``: e.g. the run of svm, ward,
threshold and capture_point and the run of the CNN alone; the same data set and seed, so the same folds), prints
the fold means, the lead / FPR / FNR by sector beside the oracle, and the fall-direction accuracy, and with
``--figure PATH`` draws the lead against the push azimuth for all of them.

Usage::

    python benchmarks/whole_tables.py --runs outputs/study3d/g1_ideal outputs/study3d/g1_ideal_cnn \\
        --figure docs/figures/lead_polar_g1_3d.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from falldet.data.store import read_dataset
from falldet.experiments.reports.directions import SECTORS, plot_polar, sector_table
from falldet.learn.metrics.bounds import oracle_lead_times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, nargs="+", required=True)
    parser.add_argument("--figure", type=Path)
    args = parser.parse_args()
    results = [json.loads((run / "results.json").read_text()) for run in args.runs]
    datasets = {r["dataset"] for r in results}
    if len(datasets) != 1:
        raise SystemExit(f"the runs are of different data sets: {sorted(datasets)}")
    trajectories, samples = read_dataset(Path(datasets.pop()))
    predictions = pd.concat([pd.read_parquet(run / "predictions.parquet") for run in args.runs], ignore_index=True)
    oracle = oracle_lead_times(samples[["trajectory_id", "t"]], trajectories)
    summary = pd.DataFrame([{"detector": name, "fpr": e["summary"]["fpr"], "fnr": e["summary"]["fnr"],
                             "lead": e["summary"]["mean_lead_time"], "tlt": e["summary"]["training_lead_time"]}
                            for r in results for name, e in r["detectors"].items()])
    print(f"{len(trajectories)} trajectories, {int(trajectories['fell'].sum())} fell; oracle "
          f"{results[0]['oracle']['mean_lead_time']:.3f} s (fold mean)\n")
    print(summary.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    table = sector_table(predictions, trajectories, oracle)
    order = [*SECTORS.values(), "all"]
    for value in ("lead", "fpr", "fnr"):
        pivot = table.pivot(index="sector", columns="detector", values=value).reindex(order)
        if value == "lead":
            pivot["oracle"] = table.groupby("sector")["oracle_lead"].first().reindex(order)
        print(f"\n{value} by sector")
        print(pivot.to_string(float_format=lambda v: f"{v:.3f}"))
    print("\nfall direction at the declaration (true positives): side / sector accuracy, median error (deg)")
    for r in results:
        for name, e in r["directions"]["fall_direction"].items():
            cells = "  ".join(f"{p}: {e[p]['side_accuracy']:.2f} / {e[p]['sector_accuracy']:.2f} / "
                              f"{e[p]['median_error_deg']:.1f}" for p in ("com_velocity", "capture_edge"))
            print(f"{name:14s} n_tp={e['n_tp']:4d}  {cells}")
    if args.figure:
        plot_polar(predictions, trajectories, oracle, args.figure)
        print(f"\nfigure: {args.figure}")


if __name__ == "__main__":
    main()
