"""What ``+experiment=transfer`` reports besides the evaluations: each robot's data and scales, the ranges of its
features, and results.md's tables (:mod:`falldet.experiments.runs.transfer` runs it)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from falldet.data.store import write_text_atomic
from falldet.experiments.app.config import RunConfig
from falldet.experiments.app.registry import MODEL_BASED, input_names
from falldet.experiments.reports.numbers import MISSING, number
from falldet.learn.scaling import FEATURE_UNITS, RobotScale
from falldet.learn.windows import select_samples

#: The quantiles of feature_ranges.csv.
QUANTILES: tuple[float, ...] = (0.05, 0.5, 0.95)


def feature_ranges(features_df: pd.DataFrame, trajectories: pd.DataFrame, cfg: RunConfig, robot: str,
                   scaling: str) -> pd.DataFrame:
    """Quantiles of each of the run's features over the samples the detectors see (the evaluation's selection):
    ``robot, scaling, feature, unit, q05, q50, q95``."""
    e = cfg.eval
    kept = select_samples(features_df, trajectories, t_transient=e.t_transient, safe_duration=e.safe_duration,
                          incipient_from_onset=e.incipient_from_onset)
    rows = []
    rule_features = [input_names(d, cfg)[0] for d in cfg.detectors if d in MODEL_BASED]
    for name in dict.fromkeys([*cfg.features.names, *rule_features]):
        q = np.quantile(kept[name].to_numpy(dtype=float), QUANTILES)
        unit = FEATURE_UNITS[name] if scaling == "raw" else "1"
        rows.append({"robot": robot, "scaling": scaling, "feature": name, "unit": unit}
                    | {f"q{round(100 * p):02d}": float(v) for p, v in zip(QUANTILES, q, strict=True)})
    return pd.DataFrame(rows)


def robot_summary(dataset_dir: Path, trajectories: pd.DataFrame, scale: RobotScale,
                  oracle: dict[str, Any]) -> dict[str, Any]:
    """A robot's entry of results.json: its data set, how many fell, the onset-to-fall medians, scales, oracle."""
    fell = trajectories[trajectories["fell"].astype(bool)]
    by_type = trajectories.groupby("fault_type")["fell"]
    return {
        "dataset": str(Path(dataset_dir).resolve()),
        "n_trajectories": int(len(trajectories)),
        "n_fell": int(len(fell)),
        "fell_fraction": {str(k): float(v) for k, v in by_type.mean().items()},
        "onset_to_fall_median": {str(k): float(v) for k, v in
                                 (fell["t_fall"] - fell["onset"]).groupby(fell["fault_type"]).median().items()},
        "scale": scale.to_dict(),
        "oracle_lead_time": oracle["mean_lead_time"],
    }




def _rates(entry: dict[str, Any], fraction: bool = True) -> str:
    """``FPR / FNR / lead (s)`` (and ``/ of the oracle``) of one evaluation entry."""
    s = entry["summary"]
    cells = [number(s["fpr"]), number(s["fnr"]), number(s["mean_lead_time"])]
    return " / ".join(cells + ([number(entry["lead_fraction"], 2)] if fraction else []))


def evaluation_rows(summary: dict[str, Any]) -> list[str]:
    """The main table: per pair and detector, the tested robot in-domain beside the transfer in each scaling."""
    scalings = summary["scalings"]
    lines = ["| train -> test | detector | test robot in-domain: FPR / FNR / lead (s) / of its oracle | "
             + " | ".join(f"{s}: FPR / FNR / lead (s) / of the oracle" for s in scalings) + " |",
             "|---|---|---|" + "---|" * len(scalings)]
    for pair in summary["pairs"]:
        a, b = pair["train_robot"], pair["test_robot"]
        for name, own in summary["robots"][b]["in_domain"].items():
            cells = [_rates(pair["scalings"][s][name]) for s in scalings]
            lines.append(f"| {a} -> {b} | {name} | {_rates(own)} | " + " | ".join(cells) + " |")
    return lines


def robot_rows(summary: dict[str, Any]) -> list[str]:
    """Each robot's data, scales and in-domain leads."""
    detectors = list(dict.fromkeys(d for r in summary["robots"].values() for d in r["in_domain"]))
    lines = ["| robot | trajectories (fell) | fell abrupt / incipient | onset-to-fall median abrupt / incipient (s) | "
             "length l (m) | mass (kg) | time sqrt(l/g) (s) | oracle (s) | "
             + " | ".join(f"{d} in-domain lead (s), TLT (s)" for d in detectors) + " |",
             "|---|---|---|---|---|---|---|---|" + "---|" * len(detectors)]
    for name, r in summary["robots"].items():
        fell, fall = r["fell_fraction"], r["onset_to_fall_median"]
        own = [r["in_domain"].get(d) for d in detectors]  # a pool's member has none of its own
        leads = [f"{number(e['summary']['mean_lead_time'])}, {number(e['summary']['training_lead_time'], 2)}"
                 if e else MISSING for e in own]
        lines.append(f"| {name} | {r['n_trajectories']} ({r['n_fell']}) | "
                     f"{' / '.join(number(fell.get(k), 2) for k in ('abrupt', 'incipient'))} | "
                     f"{' / '.join(number(fall.get(k), 2) for k in ('abrupt', 'incipient'))} | "
                     f"{r['scale']['length']:.3f} | {r['scale']['mass']:.2f} | {r['scale']['time']:.3f} | "
                     f"{number(r['oracle_lead_time'])} | " + " | ".join(leads) + " |")
    return lines


def range_rows(ranges: pd.DataFrame) -> list[str]:
    """Per feature and scaling, each robot's 5-95 % range of the samples the detectors see."""
    robots = list(dict.fromkeys(ranges["robot"]))
    lines = ["| feature | unit | " + " | ".join(f"{r} 5-95 %" for r in robots) + " |",
             "|---|---|" + "---|" * len(robots)]
    for (feature, scaling), group in ranges.groupby(["feature", "scaling"], sort=False):
        by_robot = group.set_index("robot")
        cells = [f"{by_robot.at[r, 'q05']:.3g} to {by_robot.at[r, 'q95']:.3g}" for r in robots]
        lines.append(f"| {feature} ({scaling}) | {group['unit'].iloc[0]} | " + " | ".join(cells) + " |")
    return lines


def rule_rows(summary: dict[str, Any]) -> list[str]:
    """The threshold baseline's in-domain rule per robot: feature and threshold on its change (fold medians)."""
    lines = ["| robot | feature (folds) | threshold on the change over the span, median: raw / dimensionless |",
             "|---|---|---|"]
    for name, r in summary["robots"].items():
        rules = r["in_domain"].get("threshold", {}).get("rules", [])
        if rules:
            features = pd.Series([x["feature"] for x in rules]).value_counts()
            named = ", ".join(f"{f} ({n})" for f, n in features.items())
            raw = float(np.median([x["sign"] * x["threshold"] for x in rules]))
            scaled = float(np.median([x["sign"] * x["threshold_dimensionless"] for x in rules]))
            lines.append(f"| {name} | {named} | {raw:.4g} / {scaled:.4g} |")
    return lines if len(lines) > 2 else []


def write_transfer_md(path: Path, summary: dict[str, Any], cfg: RunConfig, ranges: pd.DataFrame) -> Path:
    """results.md of a transfer run: the evaluations, the robots, the feature ranges, the threshold rules."""
    e = cfg.eval
    pairs = ", ".join(f"{p['train_robot']} -> {p['test_robot']}" for p in summary["pairs"])
    notes = (
        f"Detectors trained on one robot, tested on another ({pairs}): fault types {list(cfg.fault_types)}, "
        f"{e.n_folds} folds. Fold k's model is fitted on the training robot's fold-k training part, its training "
        f"lead time searched on its training + validation parts (bounds FPR <= {e.max_fpr}, FNR <= {e.max_fnr}), "
        "and scores the test robot's fold-k test part, the test sets of the test robot's own in-domain evaluation; "
        "fold means. `dimensionless`: each feature over its robot's scale of its unit (lengths over the standing CoM "
        "height l, velocities over sqrt(g l), angular rates times sqrt(l/g), angular momenta over m l sqrt(g l); "
        "falldet/learn/scaling.py); the detectors are invariant to each feature's units, so their in-domain figures "
        "are the same with either scaling. The model-based rules (capture_point, edge_time, cop_edge) read "
        "features in foot lengths, the same in either scaling: their margin is physical, not learnt per robot. "
        "A pool (transfer.mode=pooled | hold_out) trains on its robots' dimensionless features together."
    )
    text = ["# Transfer across robots", "", notes, "", *evaluation_rows(summary), "", "## Robots", "",
            *robot_rows(summary), "", "## Feature ranges", "", *range_rows(ranges)]
    rules = rule_rows(summary)
    if rules:
        text += ["", "## The threshold baseline's rule", "", *rules]
    text += ["", *(f"Data set {name}: `{r['dataset']}`." for name, r in summary["robots"].items()), ""]
    write_text_atomic("\n".join(text), path)
    return path


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """One line per pair, scaling and detector: FPR, FNR, lead and its fraction of the oracle, beside in-domain."""
    labels = [f"{pair['train_robot']} -> {pair['test_robot']}" for pair in summary["pairs"]]
    names = [name for pair in summary["pairs"] for detectors in pair["scalings"].values() for name in detectors]
    width, named = max([18, *(len(label) + 2 for label in labels)]), max([10, *(len(n) + 1 for n in names)])
    lines = [f"{'pair':<{width}}{'features':<14}{'detector':<{named}}{'FPR':>7}{'FNR':>7}{'lead (s)':>10}"
             f"{'/oracle':>9}{'  in-domain lead':>17}"]
    for label, pair in zip(labels, summary["pairs"], strict=True):
        own = summary["robots"][pair["test_robot"]]["in_domain"]
        for scaling, detectors in pair["scalings"].items():
            for name, entry in detectors.items():
                s = entry["summary"]
                lines.append(f"{label:<{width}}{scaling:<14}{name:<{named}}{s['fpr']:>7.3f}{s['fnr']:>7.3f}"
                             f"{number(s['mean_lead_time']):>10}{number(entry['lead_fraction'], 2):>9}"
                             f"{number(own[name]['summary']['mean_lead_time']):>17}")
    return lines


__all__ = ["QUANTILES", "evaluation_rows", "feature_ranges", "range_rows", "robot_rows", "robot_summary",
           "rule_rows", "summary_lines", "write_transfer_md"]
