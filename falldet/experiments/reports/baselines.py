"""The model-based baselines of a run (docs/baselines.md): results.json's ``baselines`` block, its results.md
section and the line the run prints.

For each model-based rule of the run (:data:`~falldet.experiments.app.registry.MODEL_BASED`): its
tuned number per fold, lead, FPR, FNR and fraction of the oracle's lead. The *best* rule is the one
with the fewest errors (FPR + FNR, fold means), then the longest lead; every other detector is set
against it: the lead difference, and whether it beats the rule (a longer lead at no worse FPR and FNR,
:func:`~falldet.learn.metrics.bounds.beats`) or the rule beats it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from falldet.experiments.app.registry import DETECTOR_CLASSES, MODEL_BASED
from falldet.experiments.reports.numbers import MISSING, number
from falldet.learn.evaluation import Evaluation
from falldet.learn.metrics.bounds import beats

_ERROR_TOL = 1e-9  # fold-mean rates closer than this count as equal when ranking the rules


def _rule_entry(ev: Evaluation, oracle_lead: float) -> dict[str, Any]:
    cls = DETECTOR_CLASSES[ev.detector]
    s = ev.summary
    numbers = [getattr(f.model, f"{cls.parameter}_") if f.model is not None else None for f in ev.folds]
    return {"parameter": cls.parameter, "unit": cls.unit, "feature": cls.feature, "numbers": numbers,
            "mean_lead_time": s.mean_lead_time, "fpr": s.fpr, "fnr": s.fnr, "early_alarm_rate": s.early_alarm_rate,
            "lead_fraction": s.mean_lead_time / oracle_lead if oracle_lead > 0 else float("nan"),
            "all_feasible": s.all_feasible}


def _rank(entry: Mapping[str, Any]) -> tuple[float, float]:
    """Fewest errors first (equal within :data:`_ERROR_TOL`), then the longest lead (a rule that never declares
    last)."""
    lead = entry["mean_lead_time"]
    return round((entry["fpr"] + entry["fnr"]) / _ERROR_TOL), -lead if math.isfinite(lead) else math.inf


def baselines_block(evaluations: Mapping[str, Evaluation], oracle: Mapping[str, Any]) -> dict[str, Any] | None:
    """results.json's ``baselines``: ``{"rules": {name: entry}, "best": name, "against_best": {detector: ...}}``;
    None when the run has no model-based rule."""
    rules = {name: _rule_entry(ev, oracle["mean_lead_time"]) for name, ev in evaluations.items() if name in MODEL_BASED}
    if not rules:
        return None
    best = min(rules, key=lambda name: _rank(rules[name]))
    best_summary = evaluations[best].summary.to_dict()
    against = {}
    for name, ev in evaluations.items():
        if name == best:
            continue
        summary = ev.summary.to_dict()
        against[name] = {"lead_difference": summary["mean_lead_time"] - best_summary["mean_lead_time"],
                         "beats_best": beats(summary, best_summary), "beaten_by_best": beats(best_summary, summary)}
    return {"rules": rules, "best": best, "against_best": against}


def _verdict(entry: Mapping[str, Any]) -> str:
    if entry["beats_best"]:
        return "ahead"
    return "**behind**" if entry["beaten_by_best"] else "neither (a longer lead at more errors, or the reverse)"


def baselines_markdown(block: Mapping[str, Any]) -> str:
    """results.md's "Model-based baselines" section: the rules' numbers per fold, then each detector against the
    best rule."""
    lines = ["| Rule | tuned number per fold | lead (s) | of the oracle | FPR | FNR | feasible on train + val |",
             "|---|---|---|---|---|---|---|"]
    for name, r in block["rules"].items():
        numbers = ", ".join(number(n, 3) for n in r["numbers"])
        lines.append(f"| {name} | {r['parameter']} ({r['unit']}): {numbers} | {number(r['mean_lead_time'], 2)} | "
                     f"{number(r['lead_fraction'], 2)} | {number(r['fpr'], 3)} | {number(r['fnr'], 3)} | "
                     f"{'yes' if r['all_feasible'] else 'no'} |")
    best = block["best"]
    lines += ["", f"Best rule (fewest errors, then the longest lead): `{best}`.", "",
              f"| Detector | lead minus `{best}`'s (s) | against `{best}` |", "|---|---|---|"]
    for name, a in block["against_best"].items():
        lines.append(f"| {name} | {number(a['lead_difference'], 3)} | {_verdict(a)} |")
    return "\n".join(lines)


BASELINES_NOTE = """\
The rules read one support-edge feature each (foot lengths; docs/baselines.md): `capture_point` the
capture point's distance past the toe or heel, `edge_time` the time it needs to reach the edge,
`cop_edge` the centre of pressure's distance to the edge over the last few samples. Each one's number is
chosen on train + validation as the smallest that meets the FPR / FNR bounds (no training lead time: a
rule has nothing to learn; the TLT column shows a dash). A detector is *ahead* of the best rule when its
mean lead is longer at no worse FPR and FNR, *behind* when the rule is ahead of it."""


def baseline_line(block: Mapping[str, Any] | None) -> str | None:
    """The line the run prints under its summary: the best rule and who is ahead of it."""
    if block is None:
        return None
    best = block["best"]
    ahead = [n for n, a in block["against_best"].items() if a["beats_best"]]
    behind = [n for n, a in block["against_best"].items() if a["beaten_by_best"]]
    return (f"best model-based rule: {best}; ahead of it: {', '.join(ahead) or MISSING}; "
            f"behind it: {', '.join(behind) or MISSING}")


__all__ = ["BASELINES_NOTE", "baseline_line", "baselines_block", "baselines_markdown"]
