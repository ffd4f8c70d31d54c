"""Honest bounds on the lead time: the oracle, and the comparison with the one-feature baseline.

The oracle declares every fall at the first sample at or after the fault's onset, the
earliest moment any detector can be right (a declaration before an abrupt push, or an
intermittent fault's second push, is an early alarm, and incipient trajectories are kept
from their onset on; ``onset`` is the second push of an intermittent fault). Its lead time
``t_fall - t_first`` bounds every detector's from above, so a detector's lead reads best
as a fraction of it. On noise-free data where one number decides the outcome, the paper's
detectors sit near this bound; the ``threshold`` baseline says how much of that a single
feature already buys.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from falldet.errors import DatasetError
from falldet.learn.model_selection.splits import FoldSplit
from falldet.learn.windows import check_trajectories


def oracle_lead_times(samples: pd.DataFrame, trajectories: pd.DataFrame) -> pd.DataFrame:
    """Per falling trajectory: ``trajectory_id, t_first`` (first sample at or after the onset) and ``lead_time``.

    ``samples`` is any per-sample table with ``trajectory_id, t`` (the samples or the
    features table). A falling trajectory with no sample in ``[onset, t_fall)`` is an error.
    """
    check_trajectories(trajectories)
    falls = trajectories.loc[trajectories["fell"].astype(bool), ["trajectory_id", "onset", "t_fall"]]
    merged = samples[["trajectory_id", "t"]].merge(falls, on="trajectory_id", how="inner")
    after = merged[(merged["t"] >= merged["onset"]) & (merged["t"] < merged["t_fall"])]
    first = after.groupby("trajectory_id", sort=True)["t"].min().rename("t_first")
    missing = np.setdiff1d(falls["trajectory_id"].to_numpy(), first.index.to_numpy())
    if missing.size:
        raise DatasetError(f"falling trajectories with no sample between onset and fall: {missing[:5].tolist()}")
    out = falls.set_index("trajectory_id").join(first).reset_index()
    out["lead_time"] = out["t_fall"] - out["t_first"]
    return out[["trajectory_id", "t_first", "lead_time"]]


def oracle_summary(oracle: pd.DataFrame, folds: Sequence[FoldSplit]) -> dict[str, Any]:
    """The oracle per fold (mean over the fold's falling test trajectories), their mean and the pooled mean.

    ``mean_lead_time`` is the mean of the fold means, as the detectors' summaries are.
    """
    by_id = oracle.set_index("trajectory_id")["lead_time"]
    rows = []
    for split in folds:
        lead = by_id.reindex(split.test).dropna()
        rows.append({"fold": split.fold, "n_fall": int(lead.size),
                     "mean_lead_time": float(lead.mean()) if lead.size else float("nan")})
    tested = by_id.reindex(np.concatenate([s.test for s in folds])).dropna()
    return {
        "mean_lead_time": float(np.nanmean([r["mean_lead_time"] for r in rows])) if rows else float("nan"),
        "mean_lead_time_pooled": float(tested.mean()) if tested.size else float("nan"),
        "n_fall": int(tested.size),
        "folds": rows,
    }


def beats(summary: Mapping[str, Any], baseline: Mapping[str, Any]) -> bool:
    """Whether a detector beats the baseline: a longer mean lead at no worse FPR and FNR (fold means)."""
    tol = 1e-12
    lead, base = summary["mean_lead_time"], baseline["mean_lead_time"]
    longer = np.isfinite(lead) and (not np.isfinite(base) or lead > base)  # a baseline that never declares: any lead
    return bool(longer and summary["fpr"] <= baseline["fpr"] + tol and summary["fnr"] <= baseline["fnr"] + tol)
