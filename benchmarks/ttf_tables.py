"""The time-to-fall and CNN tables of docs/results.md and docs/cnn.md, from ``eval.ttf=true`` runs' results.json.

Usage::

    python benchmarks/ttf_tables.py outputs/both/<ideal> outputs/both/<realistic> [--detector svm]

Per run (labelled by its sensing): the detectors beside the oracle (fold means of FPR, FNR,
lead, TLT, and the folds at FPR = FNR = 0), the predicted time to fall at each detector's
declarations (fold means of the mean, median and largest absolute error and of the lead
error ``|mean predicted - mean actual lead|``, against the issue's anchors 0.05 s and 0.03 s),
``--detector``'s per-fold and per-fault-type table, the CNN head against the trees when the run
has it, and the stage wall times of timings.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

MAE_ANCHOR, LEAD_ANCHOR = 0.05, 0.03


def sensing(run: Path) -> str:
    """``ideal`` or ``realistic, randomized`` from the run's .hydra/overrides.yaml (or the directory name)."""
    path = run / ".hydra" / "overrides.yaml"
    text = path.read_text() if path.exists() else run.name
    kind = "realistic" if "sensors=realistic" in text else "ideal"
    return kind + (", randomized robots" if "variability=randomized" in text else "")


def f(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def detectors_table(r: dict) -> list[str]:
    lines = ["| detector | FPR | FNR | lead (s) | of oracle | TLT (s) | folds at FPR = FNR = 0 |",
             "|---|---|---|---|---|---|---|"]
    oracle = r["oracle"]["mean_lead_time"]
    for name, entry in r["detectors"].items():
        s = entry["summary"]
        zero = sum(1 for fold in entry["folds"] if fold["fpr"] == 0 and fold["fnr"] == 0)
        lines.append(f"| {name} | {f(s['fpr'])} | {f(s['fnr'])} | {f(s['mean_lead_time'])} | "
                     f"{f(s['mean_lead_time'] / oracle, 2)} | {f(s['training_lead_time'], 2)} | "
                     f"{zero} / {len(entry['folds'])} |")
    lines.append(f"| oracle | | | {f(oracle)} | 1.00 | | |")
    return lines


def fold_means(entry: dict, kind: str) -> dict[str, float]:
    """Fold means of the errors of one fault type (``all``: every TP), the lead error as |mean error|."""
    rows = [fold[kind] for fold in entry["folds"] if kind in fold and fold[kind]["n"]]
    return {"n": sum(r["n"] for r in rows), "mae": np.mean([r["mean_abs_error"] for r in rows]),
            "median": np.mean([r["median_abs_error"] for r in rows]), "max": max(r["max_abs_error"] for r in rows),
            "lead": np.mean([abs(r["mean_error"]) for r in rows]),
            "predicted": np.mean([r["mean_predicted"] for r in rows]),
            "actual": np.mean([r["mean_actual"] for r in rows])}


def ttf_summary(ttf: dict) -> list[str]:
    lines = ["| detector | fault type | TPs | mean abs (s) | median abs (s) | max abs (s) | mean predicted lead (s) | "
             "mean actual lead (s) | lead error (s) | anchors met |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, entry in ttf.items():
        for kind in ("all", "abrupt", "incipient"):
            m = fold_means(entry, kind)
            met = "yes" if m["mae"] <= MAE_ANCHOR and m["lead"] <= LEAD_ANCHOR else "no"
            lines.append(f"| {name} | {kind} | {m['n']} | {f(m['mae'])} | {f(m['median'])} | {f(m['max'])} | "
                         f"{f(m['predicted'])} | {f(m['actual'])} | {f(m['lead'])} | {met if kind == 'all' else ''} |")
    return lines


def per_fold(entry: dict) -> list[str]:
    lines = ["| fold | fault type | TPs | mean error (s) | mean abs (s) | median abs (s) | max abs (s) | "
             "mean predicted lead (s) | mean actual lead (s) |", "|---|---|---|---|---|---|---|---|---|"]
    for fold in entry["folds"]:
        for kind in ("all", "abrupt", "incipient"):
            s = fold.get(kind)
            if s and s["n"]:
                lines.append(f"| {fold['fold']} | {kind} | {s['n']} | {f(s['mean_error'])} | "
                             f"{f(s['mean_abs_error'])} | {f(s['median_abs_error'])} | {f(s['max_abs_error'])} | "
                             f"{f(s['mean_predicted'])} | {f(s['mean_actual'])} |")
    return lines


def head_table(r: dict) -> list[str]:
    lines = ["| detector | trees: mean abs (s) | trees: lead error (s) | trees: max abs (s) | CNN head: mean abs (s) | "
             "CNN head: lead error (s) | CNN head: max abs (s) |", "|---|---|---|---|---|---|---|"]
    for name in r["ttf"]:
        t, c = fold_means(r["ttf"][name], "all"), fold_means(r["ttf_cnn_head"][name], "all")
        lines.append(f"| {name} | {f(t['mae'])} | {f(t['lead'])} | {f(t['max'])} | {f(c['mae'])} | {f(c['lead'])} | "
                     f"{f(c['max'])} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--detector", default="svm", help="the detector of the per-fold table (default svm)")
    args = parser.parse_args()
    for run in args.runs:
        r = json.loads((run / "results.json").read_text())
        stages = json.loads((run / "timings.json").read_text())["stages"]
        print(f"## {sensing(run)}: {run}\n")
        print("\n".join(detectors_table(r)) + "\n")
        print("Time to fall at the declarations, fold means (lead error: |mean predicted - mean actual lead| per "
              f"fold; anchors: mean abs <= {MAE_ANCHOR} s and lead error <= {LEAD_ANCHOR} s):\n")
        print("\n".join(ttf_summary(r["ttf"])) + "\n")
        print(f"Per fold, at the {args.detector} declarations:\n")
        print("\n".join(per_fold(r["ttf"][args.detector])) + "\n")
        if "ttf_cnn_head" in r:
            print("CNN time-to-fall head against the trees, fold means at the same declarations:\n")
            print("\n".join(head_table(r)) + "\n")
            print(f"CNN head fit per fold (s): {[round(s, 1) for s in r['ttf_cnn_head_regressor']['fit_s']]}; "
                  f"trees: {[round(s, 1) for s in r['ttf_regressor']['fit_s']]}\n")
        print("Stages (s): " + ", ".join(f"{k} {v:.0f}" for k, v in stages.items()) + "\n")


if __name__ == "__main__":
    main()
