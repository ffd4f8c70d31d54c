"""Choosing a model-based rule's number on train + validation under the FPR / FNR bounds (a rule has no labels to
learn, so no training lead time is searched for it).

A rule (:class:`~falldet.learn.detectors.support_edge.SupportEdgeRule`) declares a trajectory at the
first window whose *latched* risk (the smallest risk of the last ``n_monitor`` windows, so that
``n_monitor`` consecutive windows are faulty) exceeds ``theta``. A trajectory's declaration time
changes with ``theta`` only where ``theta`` crosses a *record* of its latched risk (a value above
every earlier one): below the j-th record and at or above the one before it, the declaration is at
the j-th record's window; at or above the last record, never. So the outcomes of train + validation
are known for every ``theta`` from the records alone: each trajectory adds its outcome over each
record interval to difference arrays over the candidate ``theta`` (every record, and the rule's
number 0), whose cumulative sums give FPR, FNR and the lead time at every candidate, exactly and
without scoring a window twice.

The choice: the smallest feasible ``theta`` (the earliest declarations: the longest lead); with
none feasible, the one minimising FPR + FNR (the smallest on ties), as the TLT search falls back.
A rule's number is never negative (a margin past the edge, a time, a distance), so candidates
with a negative number are left out.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import clone

from falldet.learn.config import EvalConfig
from falldet.learn.metrics.outcomes import classify_outcomes
from falldet.learn.windows import Windows, check_trajectories

_COUNTED = ("TP", "FN", "early", "FP", "TN")


@dataclass
class RuleSearch:
    """Result of one fold's search: the number, whether it met the bounds, the rule fitted with it, every
    candidate's train + validation rates (``number, theta, fpr, fnr, mean_lead_time, feasible``)."""

    number: float
    feasible: bool
    model: Any
    table: pd.DataFrame = field(repr=False)
    search_s: float = 0.0


def latched_risk(risk: np.ndarray, trajectory_id: np.ndarray, n_monitor: int) -> np.ndarray:
    """The smallest risk of the last ``n_monitor`` windows of the trajectory (-inf before it has that many)."""
    risk = np.asarray(risk, dtype=float)
    out = risk.copy()
    starts = np.r_[True, trajectory_id[1:] != trajectory_id[:-1]]
    index_in_run = np.arange(len(risk)) - np.maximum.accumulate(np.where(starts, np.arange(len(risk)), 0))
    for back in range(1, n_monitor):
        shifted = np.r_[np.full(back, np.inf), risk[:-back]] if len(risk) > back else np.full(len(risk), np.inf)
        out = np.minimum(out, shifted)
    out[index_in_run < n_monitor - 1] = -np.inf
    return out


def _records(latched: np.ndarray, trajectory_id: np.ndarray, t_end: np.ndarray) -> pd.DataFrame:
    """Per trajectory, the windows whose latched risk beats every earlier one: ``trajectory_id, value, t``."""
    frame = pd.DataFrame({"trajectory_id": trajectory_id, "value": latched, "t": t_end})
    frame = frame[np.isfinite(frame["value"])]
    previous = frame.groupby("trajectory_id")["value"].cummax().groupby(frame["trajectory_id"]).shift()
    return frame[previous.isna() | (frame["value"] > previous)].reset_index(drop=True)


def _intervals(records: pd.DataFrame, table: pd.DataFrame) -> pd.DataFrame:
    """Every trajectory's outcome on each theta interval ``[low, high)``: declared at a record's time, or never."""
    declared = records.assign(high=records["value"])
    declared["low"] = declared.groupby("trajectory_id")["value"].shift().fillna(-np.inf)
    last = records.groupby("trajectory_id")["value"].max()
    never = pd.DataFrame({"trajectory_id": table["trajectory_id"]})
    never["low"] = last.reindex(never["trajectory_id"]).fillna(-np.inf).to_numpy()
    never["high"], never["t"] = np.inf, np.nan
    rows = pd.concat([declared[["trajectory_id", "low", "high", "t"]], never], ignore_index=True)
    rows = rows.merge(table, on="trajectory_id", how="left").rename(columns={"t": "t_declare"})
    rows["outcome"] = classify_outcomes(rows)
    return rows


def rates_by_theta(risk: np.ndarray, windows: Windows, trajectories: pd.DataFrame, trajectory_ids: np.ndarray,
                   n_monitor: int, candidates: np.ndarray) -> pd.DataFrame:
    """FPR, FNR and mean lead of the trajectories ``trajectory_ids`` at each candidate ``theta`` (ascending), the
    rates :func:`~falldet.learn.metrics.outcomes.outcome_metrics` gives for ``faulty = risk > theta``."""
    check_trajectories(trajectories)
    keep = np.isin(windows.trajectory_id, trajectory_ids)
    tid, t_end = windows.trajectory_id[keep], windows.t_end[keep]
    records = _records(latched_risk(np.asarray(risk)[keep], tid, n_monitor), tid, t_end)
    table = trajectories.set_index("trajectory_id").reindex(trajectory_ids).reset_index()
    table = table[["trajectory_id", "fault_type", "fell", "onset", "t_fall"]]
    rows = _intervals(records, table)
    first = np.searchsorted(candidates, rows["low"].to_numpy(), side="left")
    stop = np.searchsorted(candidates, rows["high"].to_numpy(), side="left")
    n = len(candidates)
    counts: dict[str, np.ndarray] = {}
    lead = (rows["t_fall"] - rows["t_declare"]).to_numpy(dtype=float)
    for name, mask, weight in [*((o, rows["outcome"].to_numpy() == o, None) for o in _COUNTED),
                               ("lead", rows["outcome"].to_numpy() == "TP", lead)]:
        diff = np.zeros(n + 1)
        w = np.ones(mask.sum()) if weight is None else weight[mask]
        np.add.at(diff, first[mask], w)
        np.add.at(diff, stop[mask], -w)
        counts[name] = np.cumsum(diff)[:n]
    for name in _COUNTED:  # whole counts (the cumulative sums of +-1 are exact, rounding only guards)
        counts[name] = np.rint(counts[name])
    n_fall = counts["TP"] + counts["FN"] + counts["early"]
    n_safe = counts["FP"] + counts["TN"]
    with np.errstate(invalid="ignore", divide="ignore"):
        return pd.DataFrame({"theta": candidates, "fpr": counts["FP"] / n_safe,
                             "fnr": (counts["FN"] + counts["early"]) / n_fall,
                             "mean_lead_time": np.where(counts["TP"] > 0, counts["lead"] / counts["TP"], np.nan)})


def search_rule_number(rule: Any, evaluation: Windows, trajectories: pd.DataFrame, eval_ids: np.ndarray,
                       cfg: EvalConfig, train: Windows) -> RuleSearch:
    """The rule's number chosen on the ``eval_ids`` trajectories (train + validation) under ``cfg``'s bounds
    (module doc); the returned model is ``rule`` with that number, fitted on ``train`` (the number fixed, the
    fit only records the classes)."""
    start = time.perf_counter()
    risk = rule.risk(evaluation.X)
    finite = np.unique(risk[np.isfinite(risk)])
    zero = rule.theta_of(0.0)
    candidates = np.unique(np.r_[finite, zero])
    candidates = candidates[[rule.number_of(float(c)) >= 0 for c in candidates]]
    table = rates_by_theta(risk, evaluation, trajectories, eval_ids, cfg.n_monitor, candidates)
    fpr_ok = ~(table["fpr"] > cfg.max_fpr + 1e-12)
    fnr_ok = ~(table["fnr"] > cfg.max_fnr + 1e-12)
    table["feasible"] = fpr_ok & fnr_ok
    table.insert(0, "number", [rule.number_of(float(c)) for c in table["theta"]])
    if table["feasible"].any():
        best = int(np.flatnonzero(table["feasible"].to_numpy())[0])
    else:
        best = int(np.argmin((table["fpr"].fillna(0) + table["fnr"].fillna(0)).to_numpy()))
    number = float(table["number"].iloc[best])
    return RuleSearch(number, bool(table["feasible"].iloc[best]), fit_with_number(rule, number, train, trajectories),
                      table, search_s=time.perf_counter() - start)


def fit_with_number(rule: Any, number: float, train: Windows, trajectories: pd.DataFrame) -> Any:
    """A copy of ``rule`` with its number set and fitted on ``train`` (with the number fixed, the fit only takes
    the classes, from the trajectories' outcomes: a falling trajectory's windows faulty)."""
    model = clone(rule).set_params(**{rule.parameter: number})
    fell = trajectories.set_index("trajectory_id")["fell"].reindex(train.trajectory_id).to_numpy(dtype=bool)
    return model.fit(train.X, np.where(fell, -1, 1))


__all__ = ["RuleSearch", "fit_with_number", "latched_risk", "rates_by_theta", "search_rule_number"]
