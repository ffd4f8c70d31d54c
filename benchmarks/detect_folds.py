"""A detector's ``+experiment=detect`` runs over the folds of one training run, beside its in-domain figures: per
detector, each fold's FPR, FNR and lead on the logs and the fold's own (the training run's test fold, from each
detect run's results.json ``in_domain``), then their means and the lead's difference.

Usage::

    python benchmarks/detect_folds.py outputs/<detect runs>...
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd


def row(detect_run: Path) -> dict[str, object]:
    """One detect run's figures on the logs and in domain."""
    results = json.loads((detect_run / "results.json").read_text())
    logs, own = results["metrics"], results["in_domain"]
    return {"detector": results["detector"], "fold": int(results["fold"]), "FPR": logs["fpr"], "FNR": logs["fnr"],
            "lead": logs["mean_lead_time"], "in-domain FPR": own["fpr"], "in-domain FNR": own["fnr"],
            "in-domain lead": own["mean_lead_time"], "lead - in-domain": logs["mean_lead_time"] - own["mean_lead_time"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    args = parser.parse_args()
    unfinished = [str(r) for r in args.runs if not (r / "results.json").is_file()]
    if unfinished:
        parser.error(f"no results.json in {unfinished[:3]}: not finished +experiment=detect runs")
    table = pd.DataFrame([row(r) for r in args.runs]).sort_values(["detector", "fold"])
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    means = table.drop(columns="fold").groupby("detector", sort=False).mean()
    print("\nmeans over the folds")
    print(means.to_string(float_format=lambda v: f"{v:.3f}"))


if __name__ == "__main__":
    main()
