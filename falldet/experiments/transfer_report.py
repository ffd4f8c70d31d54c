"""What ``+experiment=transfer`` reports besides the evaluations: each robot's data and scales, the ranges of its
features, and results.md's tables (:mod:`falldet.experiments.transfer` runs it)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from falldet.data.store import write_text_atomic
from falldet.experiments.config import RunConfig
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
    for name in cfg.features.names:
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


def _cell(value: Any, digits: int = 3) -> str:
    return "-" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def evaluation_rows(summary: dict[str, Any]) -> list[str]:
    """The main table: per scaling and detector, B in-domain beside A -> B (and A in-domain on A's own data)."""
    a, b = summary["train_robot"], summary["test_robot"]
    lines = ["| features | detector | trained on | tested on | FPR | FNR | early | lead (s) | of the tested robot's "
             "oracle | TLT (s) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for scaling, detectors in summary["scalings"].items():
        for name, entry in detectors.items():
            for role, (trained, tested) in (("test", (b, b)), ("transfer", (a, b)), ("train", (a, a))):
                s, mark = entry[role]["summary"], "**" if role == "transfer" else ""
                lines.append(f"| {scaling} | {name} | {mark}{trained}{mark} | {tested} | {_cell(s['fpr'])} | "
                             f"{_cell(s['fnr'])} | {_cell(s['early_alarm_rate'])} | {_cell(s['mean_lead_time'])} | "
                             f"{_cell(entry[role]['lead_fraction'], 2)} | {_cell(s['training_lead_time'], 2)} |")
    return lines


def robot_rows(summary: dict[str, Any]) -> list[str]:
    """Each robot's data and scales."""
    lines = ["| robot | trajectories (fell) | fell abrupt / incipient | onset-to-fall median abrupt / incipient (s) | "
             "length l (m) | mass (kg) | time sqrt(l/g) (s) | oracle (s) |", "|---|---|---|---|---|---|---|---|"]
    for name, r in summary["robots"].items():
        fell, fall = r["fell_fraction"], r["onset_to_fall_median"]
        lines.append(f"| {name} | {r['n_trajectories']} ({r['n_fell']}) | "
                     f"{' / '.join(_cell(fell.get(k), 2) for k in ('abrupt', 'incipient'))} | "
                     f"{' / '.join(_cell(fall.get(k), 2) for k in ('abrupt', 'incipient'))} | "
                     f"{r['scale']['length']:.3f} | {r['scale']['mass']:.2f} | {r['scale']['time']:.3f} | "
                     f"{_cell(r['oracle_lead_time'])} |")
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
    """The threshold baseline's rule (feature and threshold on its change, fold median) per robot and scaling."""
    lines = ["| features | trained on | feature (folds) | threshold on the change over the span (median) |",
             "|---|---|---|---|"]
    for scaling, detectors in summary["scalings"].items():
        entry = detectors.get("threshold")
        for role, robot in (("train", summary["train_robot"]), ("test", summary["test_robot"])):
            rules = entry[role].get("rules", []) if entry else []
            if rules:
                features = pd.Series([r["feature"] for r in rules]).value_counts()
                named = ", ".join(f"{f} ({n})" for f, n in features.items())
                median = float(np.median([r["sign"] * r["threshold"] for r in rules]))
                lines.append(f"| {scaling} | {robot} | {named} | {median:.4g} |")
    return lines if len(lines) > 2 else []


def write_transfer_md(path: Path, summary: dict[str, Any], cfg: RunConfig, ranges: pd.DataFrame) -> Path:
    """results.md of a transfer run: the evaluations, the robots, the feature ranges, the threshold rules."""
    a, b, e = summary["train_robot"], summary["test_robot"], cfg.eval
    notes = (
        f"Detectors trained on **{a}**, tested on **{b}**: fault types {list(cfg.fault_types)}, {e.n_folds} folds. "
        f"Fold k's model is fitted on {a}'s fold-k training part, its training lead time searched on {a}'s "
        f"training + validation parts (bounds FPR <= {e.max_fpr}, FNR <= {e.max_fnr}), and scores {b}'s fold-k test "
        f"part, the test sets of {b}'s own in-domain evaluation; fold means. `dimensionless`: each feature over its "
        "robot's scale of its unit (lengths over the standing CoM height l, velocities over sqrt(g l), angular "
        "rates times sqrt(l/g), angular momenta over m l sqrt(g l); falldet/learn/scaling.py)."
    )
    text = [f"# Transfer: {a} -> {b}", "", notes, "", *evaluation_rows(summary), "",
            f"Oracle on {b}: {summary['oracle']['mean_lead_time']:.3f} s.", "", "## Robots", "", *robot_rows(summary),
            "", "## Feature ranges", "", *range_rows(ranges)]
    rules = rule_rows(summary)
    if rules:
        text += ["", "## The threshold baseline's rule", "", *rules]
    text += ["", *(f"Data set {name}: `{r['dataset']}`." for name, r in summary["robots"].items()), ""]
    write_text_atomic("\n".join(text), path)
    return path


__all__ = ["QUANTILES", "evaluation_rows", "feature_ranges", "range_rows", "robot_rows", "robot_summary",
           "rule_rows", "write_transfer_md"]
