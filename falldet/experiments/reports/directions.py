"""A whole 3D robot's run by push direction (docs/robots3d.md): results.json's ``directions`` block, its results.md
section, the polar figure of lead time against push azimuth, and the fall direction predicted at each declaration.

Sectors are the eight 45-degree sectors centred on forward (0), forward-left (45), left (90), ... forward-right
(315), a push's by its azimuth. Per detector and sector, pooled over the test folds (every trajectory is tested
once): FPR, FNR, the mean lead of the true positives and the oracle's mean lead (the first sample at or after the
onset) over the sector's falls.

**Fall direction.** At its declaration a detector's run also says where the robot will fall: the azimuth of the
CoM's horizontal velocity at the declaring sample (``vcom_x``, ``vcom_y``), and, for comparison, the outward
normal of the support polygon's edge nearest the capture point (``edge_azimuth``). Each is scored on the true
positives against the fall's azimuth (the CoM's horizontal shift from the start at the fall): the share within
45 degrees (the right one of forward, left, backward, right), within 22.5 degrees (the right one of eight
sectors), and the median angular error.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from falldet.experiments.reports.numbers import number
from falldet.learn.metrics.outcomes import outcome_metrics
from falldet.schema import SECTOR_AZIMUTHS

#: The eight sectors, by their centre azimuth (degrees, 0 forward, 90 to the robot's left).
SECTORS: dict[float, str] = dict(zip(SECTOR_AZIMUTHS, ("forward", "forward-left", "left", "backward-left", "backward",
                                                        "backward-right", "right", "forward-right"), strict=True))
#: The fall-direction predictors: their name and the features they read at the declaration.
PREDICTORS: dict[str, tuple[str, ...]] = {"com_velocity": ("vcom_x", "vcom_y"), "capture_edge": ("edge_azimuth",)}


def sector_of(azimuth: np.ndarray | pd.Series) -> np.ndarray:
    """The name of each azimuth's sector."""
    centres = np.array(list(SECTORS))
    index = np.round(np.asarray(azimuth, dtype=float) % 360.0 / 45.0).astype(int) % len(centres)
    return np.array(list(SECTORS.values()))[index]


def angle_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| in degrees on the circle, in [0, 180]."""
    return np.abs((np.asarray(a, dtype=float) - np.asarray(b, dtype=float) + 180.0) % 360.0 - 180.0)


def declared_features(predictions: pd.DataFrame, features: pd.DataFrame) -> pd.DataFrame:
    """The predictions with a declaration, each with the feature row of its declaring sample (the last at or
    before ``t_declare``)."""
    declared = predictions[np.isfinite(predictions["t_declare"].to_numpy(dtype=float))]
    columns = ["trajectory_id", "t", *dict.fromkeys(c for cols in PREDICTORS.values() for c in cols)]
    rows = features[columns].sort_values("t")
    merged = pd.merge_asof(declared.sort_values("t_declare"), rows, left_on="t_declare", right_on="t",
                           by="trajectory_id", direction="backward", tolerance=1e-6)
    return merged.sort_values(["detector", "trajectory_id"]).reset_index(drop=True)


def predicted_azimuths(rows: pd.DataFrame) -> dict[str, np.ndarray]:
    """Each predictor's fall azimuth (degrees) of declared rows (:func:`declared_features`)."""
    return {"com_velocity": np.degrees(np.arctan2(rows["vcom_y"], rows["vcom_x"])) % 360.0,
            "capture_edge": rows["edge_azimuth"].to_numpy(dtype=float) % 360.0}


def fall_direction_scores(predictions: pd.DataFrame, features: pd.DataFrame,
                          trajectories: pd.DataFrame) -> dict[str, dict[str, Any]]:
    """Per detector and predictor: the true positives' side and sector accuracy and median error (degrees)."""
    truth = trajectories.set_index("trajectory_id")["fall_azimuth"]
    rows = declared_features(predictions[predictions["outcome"] == "TP"], features)
    out: dict[str, dict[str, Any]] = {}
    for name, group in rows.groupby("detector", sort=False):
        fall = truth.loc[group["trajectory_id"]].to_numpy(dtype=float)
        entry: dict[str, Any] = {"n_tp": len(group)}
        for predictor, azimuth in predicted_azimuths(group).items():
            error = angle_error(azimuth, fall)
            entry[predictor] = {"side_accuracy": float((error < 45.0).mean()),
                                "sector_accuracy": float((error < 22.5).mean()),
                                "median_error_deg": float(np.median(error))}
        out[str(name)] = entry
    return out


def sector_table(predictions: pd.DataFrame, trajectories: pd.DataFrame, oracle: pd.DataFrame) -> pd.DataFrame:
    """Per detector and sector (and ``all``): trajectories, falls, FPR, FNR, lead (s), oracle lead (s), share."""
    sectors = pd.Series(sector_of(trajectories["azimuth"]), index=trajectories["trajectory_id"])
    oracle_by_id = oracle.set_index("trajectory_id")["lead_time"]
    rows = []
    for name, group in predictions.groupby("detector", sort=False):
        group = group.assign(sector=sectors.loc[group["trajectory_id"]].to_numpy())
        for sector in [*SECTORS.values(), "all"]:
            part = group if sector == "all" else group[group["sector"] == sector]
            if part.empty:
                continue
            m = outcome_metrics(part)
            falls = part.loc[part["fell"].astype(bool), "trajectory_id"]
            oracle_lead = float(oracle_by_id.reindex(falls).mean()) if len(falls) else math.nan
            rows.append({"detector": name, "sector": sector, "n": len(part), "n_fall": m.n_fall, "fpr": m.fpr,
                         "fnr": m.fnr, "lead": m.mean_lead_time, "oracle_lead": oracle_lead,
                         "of_oracle": m.mean_lead_time / oracle_lead if oracle_lead else math.nan})
    return pd.DataFrame(rows)


def directions_block(predictions: pd.DataFrame, trajectories: pd.DataFrame, features: pd.DataFrame,
                     oracle: pd.DataFrame) -> dict[str, Any]:
    """results.json's ``directions``: the sector table's rows and the fall-direction scores."""
    table = sector_table(predictions, trajectories, oracle)
    return {"sectors": table.to_dict(orient="records"),
            "fall_direction": fall_direction_scores(predictions, features, trajectories)}


def directions_markdown(block: dict[str, Any]) -> str:
    """results.md's "By push direction" section: one table per detector's sectors, then the fall direction."""
    table = pd.DataFrame(block["sectors"])
    lines = ["| detector | sector | pushes | falls | FPR | FNR | lead (s) | oracle (s) | of the oracle |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        lines.append(f"| {r.detector} | {r.sector} | {r.n} | {r.n_fall} | {number(r.fpr, 3)} | {number(r.fnr, 3)} | "
                     f"{number(r.lead, 3)} | {number(r.oracle_lead, 3)} | {number(r.of_oracle, 2)} |")
    lines += ["", "Fall direction at the declaration (true positives; within 45 degrees: the right side of four, "
              "within 22.5: the right sector of eight):", "",
              "| detector | TPs | by the CoM velocity: side / sector / median error (deg) | by the capture point's "
              "nearest edge: side / sector / median error (deg) |", "|---|---|---|---|"]
    for name, e in block["fall_direction"].items():
        cells = [f"{number(e[p]['side_accuracy'], 2)} / {number(e[p]['sector_accuracy'], 2)} / "
                 f"{number(e[p]['median_error_deg'], 1)}" for p in PREDICTORS]
        lines.append(f"| {name} | {e['n_tp']} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def plot_polar(predictions: pd.DataFrame, trajectories: pd.DataFrame, oracle: pd.DataFrame, path: Path,
               bin_deg: float = 30.0) -> Path:
    """``lead_polar.png``: each detector's mean lead time (true positives) against the push azimuth, in bins of
    ``bin_deg`` degrees, beside the oracle's; forward up, the robot's left to the left."""
    from matplotlib.figure import Figure

    azimuth = trajectories.set_index("trajectory_id")["azimuth"]
    edges = np.arange(0.0, 360.0 + bin_deg, bin_deg)
    centres = np.radians(np.append(edges[:-1] + bin_deg / 2, edges[0] + bin_deg / 2))

    def binned(ids: pd.Series, values: np.ndarray) -> np.ndarray:
        b = np.digitize(azimuth.loc[ids].to_numpy(dtype=float) % 360.0, edges) - 1
        means = np.array([values[b == k].mean() if (b == k).any() else np.nan for k in range(len(edges) - 1)])
        return np.append(means, means[0])

    fig = Figure(figsize=(6.5, 6.5), layout="constrained")
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(1)  # counter-clockwise: 90 degrees (the robot's left) to the left
    ax.plot(centres, binned(oracle["trajectory_id"], oracle["lead_time"].to_numpy()), "k--", label="oracle")
    for name, group in predictions.groupby("detector", sort=False):
        tp = group[group["outcome"] == "TP"]
        ax.plot(centres, binned(tp["trajectory_id"], (tp["t_fall"] - tp["t_declare"]).to_numpy(dtype=float)),
                marker="o", ms=3, label=str(name))
    ax.set_title("lead time (s) of the true positives by push azimuth\n(0 forward, 90 to the left)", fontsize=10)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.1), fontsize=8)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=100)
    tmp.replace(path)
    return path


__all__ = ["PREDICTORS", "SECTORS", "angle_error", "declared_features", "directions_block", "directions_markdown",
           "fall_direction_scores", "plot_polar", "predicted_azimuths", "sector_of", "sector_table"]
