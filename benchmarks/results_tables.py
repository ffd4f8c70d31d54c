"""Tables I-II of several experiment runs side by side (as in docs/results.md), from their results.json.

Usage::

    python benchmarks/results_tables.py outputs/abrupt/<time> outputs/incipient/<time> outputs/both/<time>

Prints the markdown of :func:`falldet.experiments.reports.results.results_markdown` over the runs (one
column group per experiment, the paper's numbers beside ours), then per run the data
set, wall time (timings.json) and per-detector early-alarm / feasibility counts, and each run's
oracle / baseline table.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from falldet.experiments.reports.results import bounds_table, comparison_table, lead_time_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    args = parser.parse_args()
    results: dict[str, dict[str, list]] = {}
    lines, bounds = [], []
    for run in args.runs:
        r = json.loads((run / "results.json").read_text())
        if "oracle" in r:
            bounds.append(f"\n### {r['experiment']}\n\n{bounds_table(r)}")
        t = json.loads((run / "timings.json").read_text())
        results[r["experiment"]] = {name: entry["folds"] for name, entry in r["detectors"].items()}
        lines.append(f"- `{r['experiment']}`: {run}, data set `{Path(r['dataset']).name}`, "
                     f"{r['n_trajectories']} trajectories ({r['n_fell']} fell), {t['n_windows']} windows, "
                     f"experiment {t['stages']['total']:.0f} s (data set stage {t['stages']['dataset']:.0f} s)")
    print("## Summary (fold averages)\n")
    print(comparison_table(results))
    detectors = sorted({d for per in results.values() for d in per})
    for detector in detectors:
        print(f"\n## {detector}\n")
        print(lead_time_table(results, detector))
    if bounds:
        print("\n## Honest bounds: the oracle and the one-feature baseline")
        print("\n".join(bounds))
    print("\n## Runs\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
