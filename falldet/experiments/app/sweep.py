"""Hydra callback summarising a multirun: ``sweep_summary.csv`` and ``sweep_summary.png`` in the sweep dir.

Registered in conf/config.yaml under ``hydra.callbacks``. When a multirun ends, it reads
every job's ``results.json`` (jobs without one, e.g. ``+experiment=dataset`` or a failed
job, are skipped) and writes one row per job and detector: the job's overrides, the
training lead time (the fixed ``eval.training_lead_time`` or, when searched, the fold
mean), and the fold means of FPR, FNR, early-alarm rate and lead time. The plot shows
FPR, FNR and lead time against the training lead time, one line per detector.

Typical use::

    python -m falldet.run -m +experiment=abrupt eval.training_lead_time=0.0,0.3,0.6 hydra/launcher=joblib
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.experimental.callback import Callback
from matplotlib.figure import Figure
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)

SUMMARY_COLUMNS: tuple[str, ...] = (
    "job",
    "overrides",
    "experiment",
    "detector",
    "training_lead_time",
    "tlt_fixed",
    "fpr",
    "fnr",
    "early_alarm_rate",
    "mean_lead_time",
    "all_feasible",
    "n_folds",
)


def _overrides(job_dir: Path) -> str:
    """The job's own command-line overrides (``.hydra/overrides.yaml``), space separated."""
    path = job_dir / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return ""
    return " ".join(str(o) for o in OmegaConf.load(path))


def summary_rows(results: dict[str, Any], job: str, overrides: str) -> list[dict[str, Any]]:
    """One row per detector of one job's results.json."""
    rows = []
    for name, entry in results["detectors"].items():
        summary = entry["summary"]
        fixed = entry.get("config", {}).get("training_lead_time")
        rows.append(
            {
                "job": job,
                "overrides": overrides,
                "experiment": results.get("experiment"),
                "detector": name,
                "training_lead_time": fixed if fixed is not None else summary.get("training_lead_time"),
                "tlt_fixed": fixed is not None,
                "fpr": summary.get("fpr"),
                "fnr": summary.get("fnr"),
                "early_alarm_rate": summary.get("early_alarm_rate"),
                "mean_lead_time": summary.get("mean_lead_time"),
                "all_feasible": summary.get("all_feasible"),
                "n_folds": summary.get("n_folds"),
            }
        )
    return rows


def collect(sweep_dir: Path) -> pd.DataFrame:
    """The summary table of every job directory under ``sweep_dir`` that holds a results.json."""
    rows = []
    for path in sorted(Path(sweep_dir).glob("*/results.json"), key=lambda p: (len(p.parent.name), p.parent.name)):
        try:
            results = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            log.warning("skipping %s: %s", path, exc)
            continue
        rows += summary_rows(results, path.parent.name, _overrides(path.parent))
    table = pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
    return table.sort_values(["detector", "training_lead_time", "job"], kind="stable").reset_index(drop=True)


def plot_summary(table: pd.DataFrame, path: Path) -> Path:
    """FPR, FNR and mean lead time against the training lead time, one line per detector."""
    fig = Figure(figsize=(11, 3.6))
    axes = fig.subplots(1, 3)
    for ax, (column, label) in zip(
        axes, (("fpr", "FPR"), ("fnr", "FNR"), ("mean_lead_time", "mean lead time (s)")), strict=True
    ):
        for detector, group in table.groupby("detector", sort=True):
            group = group.sort_values("training_lead_time")
            ax.plot(group["training_lead_time"], group[column].astype(float), "o-", label=detector)
        ax.set_xlabel("training lead time (s)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    experiments = ", ".join(sorted({str(e) for e in table["experiment"].dropna()}))
    fig.suptitle(f"sweep over the training lead time ({experiments}; test sets, fold means)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def write_summary(sweep_dir: Path) -> pd.DataFrame | None:
    """Write sweep_summary.csv / .png into ``sweep_dir``; None (nothing written) when no job has results."""
    sweep_dir = Path(sweep_dir)
    table = collect(sweep_dir)
    if table.empty:
        log.info("no results.json under %s: no sweep summary", sweep_dir)
        return None
    table.to_csv(sweep_dir / "sweep_summary.csv", index=False)
    plot_summary(table, sweep_dir / "sweep_summary.png")
    log.info("sweep summary: %s", sweep_dir / "sweep_summary.csv")
    return table


class SweepSummary(Callback):
    """``on_multirun_end``: summarise the sweep's results.json files (see the module doc)."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        table = write_summary(sweep_dir)
        if table is not None:
            print(f"sweep summary: {(sweep_dir / 'sweep_summary.csv').resolve()}")
            print(table[["detector", "training_lead_time", "fpr", "fnr", "mean_lead_time"]].to_string(index=False))
