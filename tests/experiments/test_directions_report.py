"""The study by push direction on a hand-made run: sectors, rates and leads per sector, the fall direction scored
at the declaration, the polar figure."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from falldet.experiments.reports.directions import (
    angle_error,
    directions_block,
    directions_markdown,
    plot_polar,
    sector_of,
)


def test_sectors_are_centred_on_the_eight_directions() -> None:
    assert list(sector_of([0.0, 22.4, 22.6, 90.0, 181.0, 292.6, 337.4, 359.0])) == [
        "forward", "forward", "forward-left", "left", "backward", "forward-right", "forward-right", "forward"]
    assert list(angle_error([350.0, 10.0, 90.0], [10.0, 350.0, 270.0])) == [20.0, 20.0, 180.0]


@pytest.fixture
def run() -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Four pushes to the left (two fall), two forward (one falls); one detector."""
    trajectories = pd.DataFrame({
        "trajectory_id": [0, 1, 2, 3, 4, 5], "azimuth": [85.0, 95.0, 90.0, 100.0, 5.0, 355.0],
        "fell": [True, True, False, False, True, False], "t_fall": [4.0, 5.0, math.nan, math.nan, 4.5, math.nan],
        "fall_azimuth": [80.0, 120.0, math.nan, math.nan, 10.0, math.nan]})
    predictions = pd.DataFrame({
        "detector": "svm", "fold": 0, "trajectory_id": [0, 1, 2, 3, 4, 5],
        "fault_type": "abrupt", "fell": trajectories["fell"], "onset": 3.0, "t_fall": trajectories["t_fall"],
        "t_declare": [3.4, 4.2, 3.9, math.nan, math.nan, math.nan], "outcome": ["TP", "TP", "FP", "TN", "FN", "TN"],
        "ttf_at_declare": math.nan})
    # the declaring samples: trajectory 0 moving at azimuth 90, trajectory 1 at 45 (75 deg off its fall at 120)
    features = pd.DataFrame({"trajectory_id": [0, 0, 1, 1, 2, 4, 5], "t": [3.37, 3.4, 4.17, 4.2, 3.9, 3.0, 3.0],
                             "vcom_x": [1.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0], "vcom_y": [0.0, 0.2, 0.0, 0.3, 0.1, 0, 0],
                             "edge_azimuth": [0.0, 90.0, 0.0, 90.0, 90.0, 0.0, 0.0]})
    oracle = pd.DataFrame({"trajectory_id": [0, 1, 4], "lead_time": [1.0, 2.0, 1.5]})
    return predictions, trajectories, features, oracle


def test_rates_and_leads_per_sector_by_hand(run) -> None:
    block = directions_block(*run)
    table = pd.DataFrame(block["sectors"]).set_index("sector")
    left, forward, everything = table.loc["left"], table.loc["forward"], table.loc["all"]
    assert (left["n"], left["n_fall"], left["fpr"], left["fnr"]) == (4, 2, 0.5, 0.0)
    assert left["lead"] == pytest.approx(((4.0 - 3.4) + (5.0 - 4.2)) / 2)  # the two TPs' leads
    assert left["oracle_lead"] == pytest.approx(1.5) and left["of_oracle"] == pytest.approx(0.7 / 1.5)
    assert (forward["n"], forward["fpr"], forward["fnr"]) == (2, 0.0, 1.0) and math.isnan(forward["lead"])
    assert (everything["n"], everything["n_fall"]) == (6, 3) and everything["fpr"] == pytest.approx(1 / 3)
    assert set(table.index) == {"left", "forward", "all"}  # only the sectors that were pushed


def test_the_fall_direction_is_scored_at_the_declaring_sample(run) -> None:
    scores = directions_block(*run)["fall_direction"]["svm"]
    assert scores["n_tp"] == 2
    # CoM velocity at the declarations: 90 deg (fall at 80: 10 off) and 45 deg (fall at 120: 75 off)
    assert scores["com_velocity"] == {"side_accuracy": 0.5, "sector_accuracy": 0.5, "median_error_deg": 42.5}
    # nearest edge: 90 for both: 10 and 30 off
    assert scores["capture_edge"] == {"side_accuracy": 1.0, "sector_accuracy": 0.5, "median_error_deg": 20.0}


def test_the_section_and_the_polar_figure_are_written(run, tmp_path) -> None:
    text = directions_markdown(directions_block(*run))
    assert "| svm | left | 4 | 2 | 0.500 | 0.000 | 0.700 | 1.500 | 0.47 |" in text
    assert "| svm | 2 | 0.50 / 0.50 / 42.5 | 1.00 / 0.50 / 20.0 |" in text
    path = plot_polar(run[0], run[1], run[3], tmp_path / "lead_polar.png")
    image = np.asarray(__import__("matplotlib.image", fromlist=["imread"]).imread(path))
    assert image.shape[0] > 300 and image.std() > 0.01  # drawn, not blank
