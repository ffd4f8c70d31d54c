"""results.md tables in the layout of the paper's Tables I and II, and the figures (Fig. 2, lead-time histogram).

``results`` everywhere is ``{scenario: {detector: [fold dict, ...]}}`` with scenarios
``abrupt``, ``incipient``, ``both`` (trained and tested on that fault set) and fold
dicts as results.json holds them (:meth:`falldet.learn.evaluation.FoldResult.to_dict`).
Figures use :class:`matplotlib.figure.Figure` directly (no pyplot, no global backend
change), which renders with Agg.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from falldet.experiments.reports.numbers import MISSING, number

SCENARIOS: tuple[str, ...] = ("abrupt", "incipient", "both")

#: The paper's average test lead times (s) per fold 1-5, FPR = FNR = 0 (Tables I and II).
PAPER_LEAD_TIME: dict[str, dict[str, tuple[float, ...]]] = {
    "nn": {
        "abrupt": (0.48, 0.46, 0.44, 0.43, 0.50),
        "incipient": (0.93, 0.91, 0.90, 0.89, 0.89),
        "both": (0.49, 0.49, 0.51, 0.51, 0.51),
    },
    "svm": {
        "abrupt": (0.50, 0.47, 0.49, 0.44, 0.51),
        "incipient": (1.0, 0.96, 0.98, 0.97, 0.96),
        "both": (0.65, 0.66, 0.66, 0.65, 0.63),
    },
}
#: The paper's "Average" rows (as printed; they round the fold means).
PAPER_AVERAGE: dict[str, dict[str, float]] = {
    "nn": {"abrupt": 0.46, "incipient": 0.91, "both": 0.50},
    "svm": {"abrupt": 0.48, "incipient": 0.97, "both": 0.65},
}
PAPER_TABLE: dict[str, str] = {"nn": "Table I (nearest-neighbour)", "svm": "Table II (SVM)"}
_ALIASES = {"nn": "nn", "ward": "nn", "nearest_neighbor": "nn", "nearest-neighbour": "nn", "svm": "svm"}


def paper_key(detector: str) -> str | None:
    """The paper's table for a detector name ('ward'/'nn' -> 'nn', 'svm' -> 'svm'), None if none."""
    return _ALIASES.get(detector.lower())




def lead_time_table(
    results: Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]],
    detector: str,
    *,
    scenarios: Sequence[str] = SCENARIOS,
) -> str:
    """Markdown table: one row per fold and an Average row; per scenario our lead time, the paper's, FPR, FNR, TLT."""
    key = paper_key(detector)
    header = ["Fold"]
    for s in scenarios:
        header += [f"{s}: lead (s)", f"{s}: paper", f"{s}: FPR", f"{s}: FNR", f"{s}: TLT (s)"]
    per_scenario = {s: pd.DataFrame(list(results.get(s, {}).get(detector, []))) for s in scenarios}
    n_folds = max(
        [len(f) for f in per_scenario.values()] + [len(PAPER_LEAD_TIME.get(key, {}).get(s, ())) for s in scenarios]
    )
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for k in range(n_folds):
        row = [str(k + 1)]
        for s in scenarios:
            folds = per_scenario[s]
            fold = folds[folds["fold"] == k + 1].iloc[0] if len(folds) and (folds["fold"] == k + 1).any() else None
            paper = PAPER_LEAD_TIME.get(key, {}).get(s, ())
            row += [
                number(None if fold is None else fold["mean_lead_time"], 2),
                number(paper[k] if k < len(paper) else None, 2),
                number(None if fold is None else fold["fpr"], 2),
                number(None if fold is None else fold["fnr"], 2),
                number(None if fold is None else fold["training_lead_time"], 2),
            ]
        lines.append("| " + " | ".join(row) + " |")
    row = ["**Average**"]
    for s in scenarios:
        folds = per_scenario[s]
        columns = ("mean_lead_time", "fpr", "fnr", "training_lead_time")
        means = {c: float(folds[c].mean()) if len(folds) else None for c in columns}
        row += [
            number(means["mean_lead_time"], 2),
            number(PAPER_AVERAGE.get(key, {}).get(s), 2),
            number(means["fpr"], 2),
            number(means["fnr"], 2),
            number(means["training_lead_time"], 2),
        ]
    lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def comparison_table(results: Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]]) -> str:
    """Markdown: fold-average lead time / FPR / FNR / early-alarm rate per scenario and detector, with the paper's."""
    lines = [
        "| Scenario | Detector | lead (s) | paper lead (s) | FPR | FNR | early alarms | TLT (s) | all folds feasible |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for scenario, per_detector in results.items():
        for detector, folds in per_detector.items():
            f = pd.DataFrame(list(folds))
            if f.empty:
                continue
            paper = PAPER_AVERAGE.get(paper_key(detector) or "", {}).get(scenario)
            feasible = bool(f["tlt_feasible"].all()) if "tlt_feasible" in f else True
            lines.append(
                f"| {scenario} | {detector} | {number(f['mean_lead_time'].mean(), 2)} | {number(paper, 2)} | "
                f"{number(f['fpr'].mean(), 3)} | {number(f['fnr'].mean(), 3)} | "
                f"{number(f['early_alarm_rate'].mean(), 3)} | "
                f"{number(f['training_lead_time'].mean(), 2)} | {'yes' if feasible else 'no'} |"
            )
    return "\n".join(lines)


def bounds_table(results_json: Mapping[str, Any]) -> str:
    """Markdown: each detector's lead beside the oracle's, as a fraction of it, and whether it beats the baseline.

    ``results_json`` is a run's results.json content (``detectors``, ``oracle`` and, when
    the baseline ran, ``baseline``).
    """
    oracle = results_json["oracle"]
    baseline = results_json.get("baseline", {})
    beaten = baseline.get("beaten_by", {})
    lines = [
        f"| Detector | lead (s) | of the oracle | FPR | FNR | beats `{baseline.get('detector', '-')}` |",
        "|---|---|---|---|---|---|",
    ]
    for name, entry in results_json["detectors"].items():
        summary = entry["summary"]
        verdict = "(the baseline)" if name == baseline.get("detector") else (
            "yes" if beaten.get(name) else "**no**" if name in beaten else MISSING)
        lines.append(f"| {name} | {number(summary['mean_lead_time'], 2)} | "
                     f"{number(oracle['lead_fraction'].get(name), 2)} | "
                     f"{number(summary['fpr'], 3)} | {number(summary['fnr'], 3)} | {verdict} |")
    lines.append(f"| oracle | {number(oracle['mean_lead_time'], 2)} | 1.00 | 0.000 | 0.000 | |")
    return "\n".join(lines)


BOUNDS_NOTE = """\
The oracle declares every fall at the first sample at or after the fault's onset: no detector
can be earlier without an early alarm, so its lead time (t_fall minus that sample, mean over the
falling test trajectories of each fold, then over folds) bounds every detector's. `threshold` is
the one-feature baseline: the change of one feature over the last few samples of a window,
thresholded just beyond its safe training extreme and tuned by the same training-lead-time search
under the same FPR / FNR bounds. A detector beats it when its mean lead is longer at no worse FPR
and FNR; where it does not, the table says **no**."""


DEFINITIONS = """\
Trajectory level, on the test sets: a falling trajectory is a true positive when the first
declaration (n_monitor consecutive faulty windows) comes before the fall and, for an abrupt fault, at
or after the push; a declaration before the push is an *early* alarm and counts as a miss in the FNR
(FNR = (FN + early) / falling); a safe trajectory with any declaration is a false positive
(FPR = FP / safe). Lead time = t_fall - t_declare, averaged over true positives; the fold's row is that
mean, the Average row the mean over folds. TLT is the training lead time chosen on train + validation.
The paper's columns are its Tables I and II (FPR = FNR = 0 there); its robot (Atalante with a wearer,
compliant ground) differs from ours, so the numbers are a reference, not a target."""


def results_markdown(
    results: Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]],
    *,
    title: str = "Fall prediction results",
    notes: str | None = None,
    figures: Sequence[str | Path] = (),
    bounds: Mapping[str, Any] | None = None,
) -> str:
    """The whole results.md text: summary, honest bounds (``bounds``: the run's results.json, when given),
    one Table I/II-style table per detector, definitions, figures."""
    detectors: list[str] = []
    for per_detector in results.values():
        detectors += [d for d in per_detector if d not in detectors]
    # Always the paper's three column groups (a scenario not run shows dashes), then any others.
    scenarios = list(SCENARIOS) + [s for s in results if s not in SCENARIOS]
    parts = [f"# {title}", ""]
    if notes:
        parts += [notes.strip(), ""]
    parts += ["## Summary (fold averages)", "", comparison_table(results), ""]
    if bounds is not None and "oracle" in bounds:
        parts += ["## Honest bounds: the oracle and the one-feature baseline", "", bounds_table(bounds), "",
                  BOUNDS_NOTE, ""]
    for detector in detectors:
        key = paper_key(detector)
        label = f" -- compare {PAPER_TABLE[key]}" if key else ""
        parts += [f"## {detector}{label}", "", lead_time_table(results, detector, scenarios=scenarios), ""]
    parts += ["## Definitions", "", DEFINITIONS, ""]
    if figures:
        parts += ["## Figures", ""] + [f"![{Path(p).stem}]({Path(p).as_posix()})" for p in figures] + [""]
    return "\n".join(parts)


def write_results_md(
    path: str | Path,
    results: Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]],
    **kwargs: Any,
) -> Path:
    """Write :func:`results_markdown` to ``path`` (keyword arguments passed on); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(results_markdown(results, **kwargs), encoding="utf-8")
    return path


# ----------------------------------------------------------------------------- multi-class (Section IV)
#: The paper's Table III: the features sequential forward selection chose (our column names).
PAPER_SFS_FEATURES: dict[str, tuple[str, ...]] = {
    "incipient": ("knee", "hip", "v_hip", "L_sum_signed"),
    "abrupt": ("p_com_x", "v_com_x", "com_minus_heel_x", "foot_x", "v_foot_z", "v_hip"),
}
#: The paper's Tables IV (nearest-neighbour) and V (SVM): per fold 1-5, (multi-class, binary) lead time (s), and
#: the Average rows as printed.
PAPER_MULTICLASS: dict[str, tuple[tuple[float, float], ...]] = {
    "nn": ((0.56, 0.49), (0.52, 0.49), (0.57, 0.51), (0.56, 0.51), (0.57, 0.51)),
    "svm": ((0.7, 0.65), (0.73, 0.66), (0.70, 0.66), (0.70, 0.65), (0.67, 0.63)),
}
PAPER_MULTICLASS_AVERAGE: dict[str, tuple[float, float]] = {"nn": (0.56, 0.5), "svm": (0.7, 0.65)}
PAPER_MULTICLASS_TABLE: dict[str, str] = {"nn": "Table IV (nearest-neighbour)", "svm": "Table V (SVM)"}


def multiclass_table(detectors: Mapping[str, Sequence[Mapping[str, Any]]], family: str) -> str:
    """Tables IV / V: per fold the multi-class and the binary lead time beside the paper's, with our rates and TLTs."""
    key = paper_key(family) or ""
    multi = pd.DataFrame(list(detectors.get(f"multiclass-{family}", [])))
    binary = pd.DataFrame(list(detectors.get(family, [])))
    paper = PAPER_MULTICLASS.get(key, ())
    lines = ["| Fold | multi-class lead (s) | paper | binary lead (s) | paper | multi-class FPR / FNR "
             "| binary FPR / FNR | TLT abrupt / incipient (s) | binary TLT (s) |", "|" + "---|" * 9]

    def pick(frame: pd.DataFrame, k: int) -> Any:
        return frame[frame["fold"] == k].iloc[0] if len(frame) and (frame["fold"] == k).any() else None

    def rates(f: Any) -> str:
        return MISSING if f is None else f"{number(f['fpr'], 3)} / {number(f['fnr'], 3)}"

    n_folds = max(len(multi), len(binary), len(paper))
    for k in range(1, n_folds + 1):
        m, b = pick(multi, k), pick(binary, k)
        p = paper[k - 1] if k <= len(paper) else (None, None)
        tlts = (MISSING if m is None else
                f"{number(m['training_lead_time_abrupt'], 2)} / {number(m['training_lead_time_incipient'], 2)}")
        lines.append(f"| {k} | {number(None if m is None else m['mean_lead_time'], 2)} | {number(p[0], 2)} "
                     f"| {number(None if b is None else b['mean_lead_time'], 2)} | {number(p[1], 2)} "
                     f"| {rates(m)} | {rates(b)} "
                     f"| {tlts} | {number(None if b is None else b['training_lead_time'], 2)} |")
    avg = PAPER_MULTICLASS_AVERAGE.get(key, (None, None))

    def mean(frame: pd.DataFrame, column: str) -> float | None:
        return float(frame[column].mean()) if len(frame) else None

    m_rates = f"{number(mean(multi, 'fpr'), 3)} / {number(mean(multi, 'fnr'), 3)}"
    b_rates = f"{number(mean(binary, 'fpr'), 3)} / {number(mean(binary, 'fnr'), 3)}"
    lines.append(f"| **Average** | {number(mean(multi, 'mean_lead_time'), 2)} | {number(avg[0], 2)} "
                 f"| {number(mean(binary, 'mean_lead_time'), 2)} | {number(avg[1], 2)} | {m_rates} | {b_rates} "
                 f"| {number(mean(multi, 'training_lead_time_abrupt'), 2)} / "
                 f"{number(mean(multi, 'training_lead_time_incipient'), 2)} "
                 f"| {number(mean(binary, 'training_lead_time'), 2)} |")
    return "\n".join(lines)


def features_table(per_fold: Mapping[Any, Mapping[str, Sequence[str]]]) -> str:
    """Table III: the paper's selected features, then each fold's abrupt and incipient features."""
    lines = ["| | incipient-fault features | abrupt-fault features |", "|---|---|---|",
             f"| paper | {', '.join(PAPER_SFS_FEATURES['incipient'])} | {', '.join(PAPER_SFS_FEATURES['abrupt'])} |"]
    for fold, f in per_fold.items():
        lines.append(f"| fold {fold} | {', '.join(f['incipient'])} | {', '.join(f['abrupt'])} |")
    return "\n".join(lines)


def identifier_table(summary: Mapping[str, Mapping[str, Any]]) -> str:
    """The identifier per composite: accuracy and the delay on abrupt faults (the paper: 0.07 s, 3 samples)."""
    lines = ["| composite | val accuracy | test accuracy | delay mean (s) | delay max (s) | delay mean (samples) "
             "| delay max (samples) | abrupt missed / early | incipient switched |", "|" + "---|" * 9]
    for name, s in summary.items():
        lines.append(f"| {name} | {number(s['val_accuracy'], 4)} | {number(s['test_accuracy'], 4)} "
                     f"| {number(s['delay_mean_s'], 3)} | {number(s['delay_max_s'], 3)} "
                     f"| {number(s['delay_mean_samples'], 2)} "
                     f"| {s['delay_max_samples']} | {s['n_abrupt_missed']} / {s['n_abrupt_early']} "
                     f"| {s['n_incipient_switched']} of {s['n_incipient']} |")
    lines.append("| paper (SVM identifier) | – | – | 0.07 | – | 3 | – | – | – |")
    return "\n".join(lines)


def multiclass_markdown(results: Mapping[str, Any]) -> str:
    """The multi-class section of results.md (Tables III-V and the identifier), from results.json's dict."""
    detectors = {name: entry["folds"] for name, entry in results["detectors"].items()}
    families = [d for d in detectors if f"multiclass-{d}" in detectors]
    parts = ["## Multi-class detection (Section IV)", ""]
    for family in families:
        key = paper_key(family)
        label = f" -- compare {PAPER_MULTICLASS_TABLE[key]}" if key in PAPER_MULTICLASS_TABLE else ""
        parts += [f"### multiclass-{family} vs {family}{label}", "", multiclass_table(detectors, family), ""]
    parts += ["### Fault-type identifier", "", identifier_table(results["identifier"]), ""]
    per_fold = {fold: f for fold, f in results["multiclass"]["features"].items()}
    parts += [f"### Features of the detectors (selection: {results['multiclass']['selection']}) -- compare Table III",
              "", features_table(per_fold), ""]
    return "\n".join(parts)


# ----------------------------------------------------------------------------- figures
def choose_trajectories(predictions: pd.DataFrame, n: int = 6, *, seed: int = 0) -> list[int]:
    """Up to n test trajectories for a decision plot: half falling (TP first), half safe, seeded."""
    rng = np.random.default_rng(seed)
    falls = predictions[predictions["fell"].astype(bool)]
    safe = predictions[~predictions["fell"].astype(bool)]
    order = {"TP": 0, "early": 1, "FN": 2}
    falls = falls.assign(_rank=falls["outcome"].map(order).fillna(3) + rng.random(len(falls))).sort_values("_rank")
    picked = list(falls["trajectory_id"][: (n + 1) // 2])
    picked += list(rng.permutation(safe["trajectory_id"].to_numpy())[: n - len(picked)])
    return [int(i) for i in picked]


def plot_decisions(
    decisions: pd.DataFrame,
    predictions: pd.DataFrame,
    path: str | Path,
    *,
    detector: str | None = None,
    fold: int | None = None,
    trajectory_ids: Sequence[int] | None = None,
    n: int = 6,
    seed: int = 0,
) -> Path:
    """Decision value vs window end time for several test trajectories, like the paper's Fig. 2.

    The red line is the threshold (0: above safe, at or below faulty), dashed verticals the
    falls, crosses the declarations. ``decisions`` / ``predictions`` are
    ``Evaluation.decisions`` / ``.predictions``; by default the first detector and fold.
    """
    detector = detector if detector is not None else str(decisions["detector"].iloc[0])
    fold = fold if fold is not None else int(decisions.loc[decisions["detector"] == detector, "fold"].min())
    dec = decisions[(decisions["detector"] == detector) & (decisions["fold"] == fold)]
    pred = predictions[(predictions["detector"] == detector) & (predictions["fold"] == fold)]
    ids = list(trajectory_ids) if trajectory_ids is not None else choose_trajectories(pred, n, seed=seed)
    fig = Figure(figsize=(8, 4.5))
    ax = fig.add_subplot()
    colours = [f"C{i % 10}" for i in range(len(ids))]
    for tid, colour in zip(ids, colours, strict=True):
        d = dec[dec["trajectory_id"] == tid]
        p = pred[pred["trajectory_id"] == tid].iloc[0]
        label = f"{tid}: {p['fault_type']}, {'fell' if p['fell'] else 'safe'} ({p['outcome']})"
        ax.plot(d["t_end"], d["decision"], ".", ms=3, color=colour, label=label)
        if p["fell"]:
            ax.axvline(p["t_fall"], color=colour, ls="--", lw=0.8)
        if np.isfinite(p["t_declare"]):
            hit = d.loc[np.isclose(d["t_end"], p["t_declare"]), "decision"]
            ax.plot([p["t_declare"]], [hit.iloc[0] if len(hit) else 0.0], "x", ms=8, color=colour)
    ax.axhline(0.0, color="red", lw=1.5, label="threshold")
    ax.set_xlabel("time of the window's last sample (s)")
    ax.set_ylabel("decision value (> 0 safe)")
    ax.set_title(f"{detector}, fold {fold}: dashed = fall, x = declaration")
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def plot_lead_time_histogram(predictions: pd.DataFrame, path: str | Path, *, bins: int = 20) -> Path:
    """Histogram of test lead times (t_fall - t_declare over true positives), one series per detector."""
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    tp = predictions[predictions["outcome"] == "TP"]
    lead = tp["t_fall"] - tp["t_declare"]
    edges = np.histogram_bin_edges(lead.to_numpy(dtype=float), bins=bins) if len(lead) else bins
    for detector, group in tp.groupby("detector", sort=True):
        values = (group["t_fall"] - group["t_declare"]).to_numpy(dtype=float)
        ax.hist(values, bins=edges, alpha=0.6, label=f"{detector} (n={values.size}, mean {values.mean():.2f} s)")
    ax.set_xlabel("lead time (s)")
    ax.set_ylabel("true-positive trajectories")
    if len(tp):
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path
