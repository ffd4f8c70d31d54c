"""``+experiment=tradeoff``: how much lead time each false-alarm budget buys.

The training-lead-time search picks the largest TLT whose detector meets ``eval.max_fpr``
on train + validation; a looser bound admits a larger TLT and so, usually, a longer lead at
the price of false alarms. This experiment reruns the same evaluation (same data, windows
and folds) for each bound in ``tradeoff.max_fpr`` and writes, into the run directory:

- ``tradeoff.csv``: one row per detector and bound: the bound, the achieved test FPR and
  FNR, the mean lead time and the chosen TLT (fold means), and the oracle's lead;
- ``tradeoff.png``: mean lead against the achieved FPR, one line per detector;
- ``results.json``: ``{"experiment", "dataset", "fault_types", "oracle", "tradeoff": [rows]}``.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.figure import Figure
from tqdm import tqdm

from falldet.checks import check_all
from falldet.experiments.app.artifacts import write_json
from falldet.experiments.app.config import RunConfig
from falldet.experiments.app.registry import make_detector
from falldet.experiments.runs.pipeline import detector_windows, start_run
from falldet.learn.evaluation import evaluate_detector

log = logging.getLogger(__name__)

TRADEOFF_COLUMNS: tuple[str, ...] = (
    "detector", "max_fpr", "fpr", "fnr", "mean_lead_time", "training_lead_time", "oracle_lead_time",
)


def run_tradeoff(cfg: RunConfig, run_dir: Path, config_yaml: str) -> pd.DataFrame:
    """Evaluate every detector at every FPR bound of ``cfg.tradeoff.max_fpr``; write the table, plot and JSON."""
    check_all(cfg.tradeoff)
    bounds = [float(b) for b in cfg.tradeoff.max_fpr]
    run = start_run(cfg, run_dir, config_yaml)
    trajectories, folds, oracle = run.trajectories, run.folds, run.oracle
    windows = detector_windows(run)
    rows: list[dict[str, Any]] = []
    for bound in tqdm(bounds, desc="FPR bounds", unit="bound"):
        ecfg = dataclasses.replace(cfg.eval, max_fpr=bound)
        for name in cfg.detectors:
            evaluation = evaluate_detector(name, make_detector(name, cfg), windows[name], trajectories, ecfg,
                                           folds=folds)
            summary = evaluation.summary
            rows.append({"detector": name, "max_fpr": bound, "fpr": summary.fpr, "fnr": summary.fnr,
                         "mean_lead_time": summary.mean_lead_time, "training_lead_time": summary.training_lead_time,
                         "oracle_lead_time": oracle["mean_lead_time"]})
            log.info("%s at max_fpr %.3f: fpr %.3f, lead %.3f s", name, bound, summary.fpr, summary.mean_lead_time)
    table = pd.DataFrame(rows, columns=list(TRADEOFF_COLUMNS))
    table.to_csv(run.run_dir / "tradeoff.csv", index=False)
    plot_tradeoff(table, run.run_dir / "tradeoff.png")
    write_json({"experiment": cfg.job, "dataset": str(run.dataset_dir.resolve()), "fault_types": list(cfg.fault_types),
                "oracle": oracle, "tradeoff": rows}, run.run_dir / "results.json")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print(f"run dir: {run.run_dir.resolve()}")
    return table


def plot_tradeoff(table: pd.DataFrame, path: Path) -> Path:
    """Mean lead time against the achieved test FPR, one line per detector, the oracle as a dashed line."""
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    for detector, group in table.groupby("detector", sort=False):
        group = group.sort_values("max_fpr")
        ax.plot(group["fpr"], group["mean_lead_time"], "o-", label=detector)
        labels: dict[tuple[float, float], list[str]] = {}  # bounds that give the same point share one label
        for row in group.itertuples():
            labels.setdefault((row.fpr, row.mean_lead_time), []).append(f"{row.max_fpr:g}")
        for point, bounds in labels.items():
            ax.annotate(",".join(bounds), point, fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.axhline(float(table["oracle_lead_time"].iloc[0]), color="k", ls="--", lw=1, label="oracle")
    ax.set(xlabel="achieved FPR (test, fold mean)", ylabel="mean lead time (s)",
           title="lead time against false alarms (labels: eval.max_fpr)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    return path


__all__ = ["TRADEOFF_COLUMNS", "plot_tradeoff", "run_tradeoff"]
