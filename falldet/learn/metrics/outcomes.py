"""Trajectory-level metrics (Section III.D): declarations, outcomes, rates.

From the windows' decisions (faulty = decision value <= 0), per trajectory:

- the declaration is the end time of the first window completing ``n_monitor``
  consecutive faulty windows (it latches: later windows do not matter);
- a falling trajectory is TP when declared before ``t_fall`` and, for an abrupt fault,
  at or after its onset; a declaration before the abrupt onset is ``'early'`` (a false
  alarm: the latched reaction happens before anything is wrong); an intermittent fault is
  treated the same relative to its second push (``onset``; the first push is not the fault);
  never declared is FN;
- a safe trajectory is FP when declared at all, else TN.

Choice: ``fnr = (FN + early) / n_fall`` -- an early alarm is a failure to predict *that*
fall, so it counts against the FNR too; ``early_alarm_rate = early / n_fall`` reports it
separately. ``fpr = FP / n_safe``. Lead time ``t_fall - t_declare`` averaged over TPs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from falldet.errors import DatasetError
from falldet.learn.windows import Windows, check_trajectories
from falldet.schema import PUSH_FAULT_TYPES

OUTCOMES: tuple[str, ...] = ("TP", "FN", "early", "FP", "TN")


# ----------------------------------------------------------------------------- declarations
def faulty_from_decision(decision: np.ndarray) -> np.ndarray:
    """Faulty windows: decision value <= 0 (predict's convention for both detectors)."""
    return np.asarray(decision) <= 0


def faulty_run_lengths(faulty: np.ndarray, trajectory_id: np.ndarray) -> np.ndarray:
    """Length of the run of consecutive faulty windows ending at each window (0 if safe), per trajectory.

    Windows of one trajectory must be contiguous and in time order (as :class:`Windows`).
    """
    f = np.asarray(faulty, dtype=bool).astype(np.int64)
    tid = np.asarray(trajectory_id)
    if f.size == 0:
        return f
    start = np.r_[True, tid[1:] != tid[:-1]]
    c = np.cumsum(f)
    reset = start | (f == 0)
    base = np.maximum.accumulate(np.where(reset, c - f, 0))
    return c - base


def declaration_index(faulty: Sequence[bool] | np.ndarray, n_monitor: int = 1) -> int:
    """Index of the window at which a single trajectory's declaration latches, or -1."""
    run = faulty_run_lengths(np.asarray(faulty, dtype=bool), np.zeros(len(faulty)))
    hits = np.flatnonzero(run >= n_monitor)
    return int(hits[0]) if hits.size else -1


def declaration_times(windows: Windows, faulty: np.ndarray, n_monitor: int = 1) -> pd.Series:
    """``t_declare`` per trajectory that has a declaration (index: trajectory_id)."""
    run = faulty_run_lengths(faulty, windows.trajectory_id)
    hit = np.flatnonzero(run >= n_monitor)
    ids, first = np.unique(windows.trajectory_id[hit], return_index=True)
    return pd.Series(windows.t_end[hit[first]], index=pd.Index(ids, name="trajectory_id"), name="t_declare")


# ----------------------------------------------------------------------------- outcomes
def classify_outcomes(table: pd.DataFrame) -> np.ndarray:
    """Outcome of each row of a table with ``fault_type, fell, onset, t_fall, t_declare`` (NaN = never)."""
    fell = table["fell"].astype(bool).to_numpy()
    t_dec = table["t_declare"].to_numpy(dtype=float)
    declared = np.isfinite(t_dec)
    abrupt = table["fault_type"].isin(PUSH_FAULT_TYPES).to_numpy()  # intermittent: onset is the second push
    onset = table["onset"].to_numpy(dtype=float)
    t_fall = table["t_fall"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        in_time = declared & (t_dec < t_fall)
        early = in_time & abrupt & (t_dec < onset)
    return np.select(
        [fell & early, fell & in_time, fell, declared],
        ["early", "TP", "FN", "FP"],
        "TN",
    )


def trajectory_outcomes(
    windows: Windows,
    faulty: np.ndarray,
    trajectories: pd.DataFrame,
    trajectory_ids: Sequence[int] | np.ndarray | None = None,
    *,
    n_monitor: int = 1,
) -> pd.DataFrame:
    """One row per trajectory (``trajectory_id, fault_type, fell, onset, t_fall, t_declare, outcome``).

    ``trajectory_ids`` defaults to those with windows; a listed trajectory without windows
    is never declared (FN if it fell, TN if safe).
    """
    check_trajectories(trajectories)
    if len(faulty) != len(windows):
        raise DatasetError(f"{len(faulty)} decisions for {len(windows)} windows")
    ids = np.unique(windows.trajectory_id) if trajectory_ids is None else np.asarray(trajectory_ids)
    table = trajectories.set_index("trajectory_id").reindex(ids)
    if table["fell"].isna().any():
        raise DatasetError("trajectory ids not in the trajectories table")
    table = table.reset_index()[["trajectory_id", "fault_type", "fell", "onset", "t_fall"]]
    table["fell"] = table["fell"].astype(bool)
    t_dec = declaration_times(windows, faulty, n_monitor)
    table["t_declare"] = t_dec.reindex(table["trajectory_id"]).to_numpy(dtype=float)
    table["outcome"] = classify_outcomes(table)
    return table


# ----------------------------------------------------------------------------- rates
@dataclass(frozen=True)
class OutcomeMetrics:
    """Counts and rates of an outcomes table (see the module doc); a rate is NaN when its denominator is 0."""

    n_fall: int
    n_safe: int
    n_tp: int
    n_fn: int
    n_early: int
    n_fp: int
    n_tn: int
    fpr: float
    fnr: float
    early_alarm_rate: float
    mean_lead_time: float

    def meets(self, max_fpr: float, max_fnr: float) -> bool:
        """Both bounds hold (a rate that is NaN for lack of trajectories does not violate its bound)."""
        return not (self.fpr > max_fpr + 1e-12) and not (self.fnr > max_fnr + 1e-12)

    def to_dict(self) -> dict[str, int | float]:
        """The fields as a dict, in order (the per-fold entries of results.json)."""
        return asdict(self)


def outcome_metrics(outcomes: pd.DataFrame) -> OutcomeMetrics:
    """Counts and rates of an outcomes table (a frame with an ``outcome`` column and, for TPs, the times)."""
    counts = outcomes["outcome"].value_counts()
    n = {k: int(counts.get(k, 0)) for k in OUTCOMES}
    n_fall = n["TP"] + n["FN"] + n["early"]
    n_safe = n["FP"] + n["TN"]
    tp = outcomes[outcomes["outcome"] == "TP"]
    lead = (tp["t_fall"] - tp["t_declare"]).to_numpy(dtype=float)
    return OutcomeMetrics(
        n_fall=n_fall,
        n_safe=n_safe,
        n_tp=n["TP"],
        n_fn=n["FN"],
        n_early=n["early"],
        n_fp=n["FP"],
        n_tn=n["TN"],
        fpr=n["FP"] / n_safe if n_safe else float("nan"),
        fnr=(n["FN"] + n["early"]) / n_fall if n_fall else float("nan"),
        early_alarm_rate=n["early"] / n_fall if n_fall else float("nan"),
        mean_lead_time=float(lead.mean()) if lead.size else float("nan"),
    )


__all__ = [
    "OUTCOMES",
    "OutcomeMetrics",
    "classify_outcomes",
    "declaration_index",
    "declaration_times",
    "faulty_from_decision",
    "faulty_run_lengths",
    "outcome_metrics",
    "trajectory_outcomes",
]
