"""Time to fall in a run directory (``eval.ttf=true``): the regressor per fold, its outputs and results.md section.

:func:`run_ttf` fits and scores the regressor on the run's windows and folds and fills each
detector's ``ttf_at_declare``; :func:`write_ttf` writes ``ttf_windows.parquet`` (the window
table of :mod:`falldet.learn.metrics.ttf`), ``ttf_<detector>.png`` (predicted against actual
time to fall after the declarations, one colour per fault type), ``models/ttf_fold<k>.skops``,
and returns the ``ttf`` entry of results.json (per detector) and the results.md section.
:func:`write_cnn_head` does the same for the CNN time-to-fall head (``ttf_cnn_windows.parquet``,
``models/ttf_cnn_fold<k>.skops``, ``results.json["ttf_cnn_head"]``) and compares it with the trees
at the same declarations; predictions.parquet's ``ttf_at_declare`` stays the trees'.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

from falldet.experiments.app.artifacts import save_model
from falldet.experiments.reports.numbers import number
from falldet.learn.metrics.ttf import TTFRun, after_declaration, attach_ttf, ttf_results

#: One colour per fault type in the figures.
FAULT_COLOURS: dict[str, str] = {"abrupt": "tab:blue", "incipient": "tab:orange", "intermittent": "tab:green"}


def attach_all(evaluations: Mapping[str, Any], ttf: TTFRun) -> None:
    """Fill ``ttf_at_declare`` in every evaluation's predictions (in place)."""
    table = ttf.windows
    for ev in evaluations.values():
        ev.predictions = attach_ttf(ev.predictions, table)


def plot_ttf(predictions: pd.DataFrame, window_table: pd.DataFrame, path: str | Path, *, detector: str,
             horizon: float) -> Path:
    """Predicted against actual time to fall on every window from a TP's declaration to its fall; the declarations
    as larger dots."""
    path = Path(path)
    rows = after_declaration(predictions, window_table)
    tp = predictions[(predictions["outcome"] == "TP")]
    fig = Figure(figsize=(6.0, 5.5))
    ax = fig.subplots()
    top = max(horizon, float(rows["ttf_true"].max()) if len(rows) else horizon) * 1.03
    ax.plot([0, top], [0, top], color="0.4", lw=1, ls="--", label="predicted = actual")
    ax.axhline(horizon, color="0.7", lw=0.8, ls=":")
    for kind, part in rows.groupby("fault_type", sort=True):
        colour = FAULT_COLOURS.get(str(kind), "tab:gray")
        ax.scatter(part["ttf_true"], part["ttf_pred"], s=2, alpha=0.3, color=colour, rasterized=True)
        dec = tp[tp["fault_type"] == kind]
        ax.scatter(dec["t_fall"] - dec["t_declare"], dec["ttf_at_declare"], s=14, color=colour, edgecolor="k",
                   lw=0.3, label=f"{kind}: at declaration (n={len(dec)}); small: after it")
    ax.set_xlim(0, top)
    ax.set_ylim(0, top)
    ax.set_xlabel("actual time to fall (s)")
    ax.set_ylabel("predicted time to fall (s)")
    ax.set_title(f"time to fall after the {detector} declarations (test folds)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path




def ttf_markdown(results: Mapping[str, Any], horizon: float, figures: list[str]) -> str:
    """The results.md section: per detector the errors at the declarations per fold and fault type, the fold means,
    and the pooled errors per 0.1 s of remaining time."""
    parts = ["## Time to fall", "",
             f"Predicted minus actual time to fall (s) at each true positive's declaration; regressor targets clipped "
             f"at {horizon} s. Lead error: mean predicted lead minus mean actual lead.", ""]
    for name, entry in results.items():
        parts += [f"### {name}", "", "| fold | fault type | n | mean error | mean abs | median abs | max abs | "
                  "mean predicted lead | mean actual lead |", "|---|---|---|---|---|---|---|---|---|"]
        for fold in [*entry["folds"], {"fold": "pooled", **entry["pooled"]}]:
            for kind, s in fold.items():
                if isinstance(s, dict):
                    cells = [s["n"], *(number(s[k]) for k in ("mean_error", "mean_abs_error", "median_abs_error",
                                                               "max_abs_error", "mean_predicted", "mean_actual"))]
                    parts.append(f"| {fold['fold']} | {kind} | " + " | ".join(str(c) for c in cells) + " |")
        s = entry["summary"]
        parts += ["", f"Fold means: mean absolute error {number(s['mean_abs_error'])} s, |lead error| "
                  f"{number(s['lead_error'])} s; largest absolute error {number(s['max_abs_error'])} s.", "",
                  "After the declarations, per 0.1 s of actual remaining time (all folds, all fault types):", "",
                  "| remaining (s) | n | mean error | mean abs | median abs | max abs |", "|---|---|---|---|---|---|"]
        for row in entry["rest_of_fall"]:
            if row["fault_type"] == "all":
                parts.append(f"| {row['ttf_from']:.1f}-{row['ttf_to']:.1f} | {row['n']} | "
                             f"{number(row['mean_error'])} | "
                             f"{number(row['mean_abs_error'])} | {number(row['median_abs_error'])} | "
                             f"{number(row['max_abs_error'])} |")
        parts.append("")
    parts += [f"![{Path(p).stem}]({p})" for p in figures] + [""]
    return "\n".join(parts)


def write_ttf(run_dir: Path, evaluations: Mapping[str, Any], ttf: TTFRun) -> tuple[dict[str, Any], str]:
    """ttf_windows.parquet, the figures and the models; returns results.json's ``ttf`` and the results.md section."""
    run_dir = Path(run_dir)
    table = ttf.windows
    table.to_parquet(run_dir / "ttf_windows.parquet", index=False)
    results, figures = {}, []
    for name, ev in evaluations.items():
        results[name] = ttf_results(ev.predictions, table, ttf.config.bin_width)
        figures.append(plot_ttf(ev.predictions, table, run_dir / f"ttf_{name}.png", detector=name,
                                horizon=ttf.config.horizon).name)
    for fold, model in ttf.models.items():
        save_model(model, run_dir / "models" / f"ttf_fold{fold}.skops")
    return results, ttf_markdown(results, ttf.config.horizon, figures)


def write_cnn_head(run_dir: Path, evaluations: Mapping[str, Any], head: TTFRun,
                   trees: Mapping[str, Any]) -> tuple[dict[str, Any], str]:
    """ttf_cnn_windows.parquet and the CNN head's models; returns results.json's ``ttf_cnn_head`` (per detector,
    as ``ttf``) and a results.md table of both regressors' fold means at each detector's declarations."""
    run_dir = Path(run_dir)
    table = head.windows
    table.to_parquet(run_dir / "ttf_cnn_windows.parquet", index=False)
    results = {name: ttf_results(attach_ttf(ev.predictions, table), table, head.config.bin_width)
               for name, ev in evaluations.items()}
    for fold, model in head.models.items():
        save_model(model, run_dir / "models" / f"ttf_cnn_fold{fold}.skops")
    parts = ["### CNN time-to-fall head against the trees", "",
             "The CNN head (the `cnn.*` network, squared loss, on the raw-signal windows; same training and test "
             "windows, same clip) and the gradient-boosted trees (on the feature windows), at the same declarations; "
             "fold means (s).", "",
             "| detector | trees: mean abs | trees: lead error | trees: max abs | CNN head: mean abs | "
             "CNN head: lead error | CNN head: max abs |", "|---|---|---|---|---|---|---|"]
    for name, entry in results.items():
        t, c = trees[name]["summary"], entry["summary"]
        parts.append(f"| {name} | " + " | ".join(number(s[k]) for s in (t, c) for k in
                                                  ("mean_abs_error", "lead_error", "max_abs_error")) + " |")
    return results, "\n".join([*parts, ""])


__all__ = ["FAULT_COLOURS", "attach_all", "plot_ttf", "ttf_markdown", "write_cnn_head", "write_ttf"]
