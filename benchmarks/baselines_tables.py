"""The model-based baselines beside the learned detectors, over several runs: the tables of docs/baselines.md.

    python benchmarks/baselines_tables.py LABEL=RUN_DIR [LABEL=RUN_DIR ...]

Each RUN_DIR is a detection run (``+experiment=both|abrupt|...``, with some of ``capture_point``,
``edge_time``, ``cop_edge`` among its detectors); its results.json is read, nothing is recomputed. Prints,
per run, one row per detector (FPR, FNR, lead, fraction of the oracle, a rule's tuned number per fold), then
the best rule against every other detector (lead difference; ahead / behind as results.md says).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from falldet.experiments.reports.numbers import MISSING, number


def run_rows(label: str, results: dict) -> list[str]:
    """Rows of the detectors table for one run."""
    rules = results.get("baselines", {}).get("rules", {})
    fraction = results["oracle"]["lead_fraction"]
    rows = []
    for name, entry in results["detectors"].items():
        s = entry["summary"]
        numbers = rules.get(name, {}).get("numbers")
        tuned = (f"{rules[name]['parameter']} " + " / ".join(number(n, 3) for n in numbers)) if numbers else MISSING
        rows.append(f"| {label} | {name} | {number(s['fpr'])} | {number(s['fnr'])} | {number(s['mean_lead_time'])} | "
                    f"{number(fraction.get(name), 2)} | {tuned} |")
    rows.append(f"| {label} | oracle | | | {number(results['oracle']['mean_lead_time'])} | 1.00 | |")
    return rows


def against_rows(label: str, results: dict) -> list[str]:
    """Rows of the best rule against every other detector of one run."""
    block = results.get("baselines")
    if not block:
        return []
    best = block["best"]
    rows = []
    for name, a in block["against_best"].items():
        verdict = "ahead" if a["beats_best"] else "behind" if a["beaten_by_best"] else "neither"
        rows.append(f"| {label} | {best} | {name} | {number(a['lead_difference'])} | {verdict} |")
    return rows


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    runs = []
    for arg in argv:
        label, _, path = arg.partition("=")
        if not path:
            print(f"error: {arg}: expected LABEL=RUN_DIR", file=sys.stderr)
            return 2
        file = Path(path) / "results.json"
        if not file.is_file():
            print(f"error: {file} does not exist", file=sys.stderr)
            return 2
        runs.append((label, json.loads(file.read_text(encoding="utf-8"))))
    print("| run | detector | FPR | FNR | lead (s) | of the oracle | tuned number per fold |")
    print("|---|---|---|---|---|---|---|")
    for label, results in runs:
        print("\n".join(run_rows(label, results)))
    print()
    print("| run | best rule | detector | lead minus the rule's (s) | against the rule |")
    print("|---|---|---|---|---|")
    for label, results in runs:
        print("\n".join(against_rows(label, results)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
