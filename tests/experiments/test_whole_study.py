"""``+experiment=both robot=g1_3d``: the whole G1 pushed from every direction, through the CLI: the study's tables
by direction recomputed from its predictions, its figure, and the refusals of what a whole or a planar robot
cannot take (one line, exit 2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.cli import run_main

from falldet.experiments.reports.directions import SECTORS, angle_error


def test_the_study_by_direction_is_the_predictions_by_sector(whole_run) -> None:
    run = whole_run["dir"]
    predictions = pd.read_parquet(run / "predictions.parquet")
    trajectories = pd.read_parquet(Path(whole_run["results"]["dataset"]) / "trajectories.parquet")
    assert {"azimuth", "fall_azimuth", "fall_geom"} <= set(trajectories.columns)
    sectors = pd.DataFrame(whole_run["results"]["directions"]["sectors"])
    assert set(sectors["detector"]) == {"svm", "threshold", "capture_point"}
    centre = np.array(list(SECTORS))[np.argmin(angle_error(trajectories["azimuth"].to_numpy()[:, None],
                                                           np.array(list(SECTORS))[None, :]), axis=1)]
    by_id = dict(zip(trajectories["trajectory_id"], np.array([SECTORS[c] for c in centre]), strict=True))
    for row in sectors.itertuples():
        part = predictions[predictions["detector"] == row.detector]
        if row.sector != "all":
            part = part[part["trajectory_id"].map(by_id) == row.sector]
        safe, falls = part[~part["fell"]], part[part["fell"]]
        assert row.n == len(part) and row.n_fall == len(falls)
        if len(safe):
            assert row.fpr == pytest.approx((safe["outcome"] == "FP").mean())
        if len(falls):
            assert row.fnr == pytest.approx(falls["outcome"].isin(["FN", "early"]).mean())
        tp = part[part["outcome"] == "TP"]
        if len(tp):
            assert row.lead == pytest.approx((tp["t_fall"] - tp["t_declare"]).mean())
    scores = whole_run["results"]["directions"]["fall_direction"]
    for name, entry in scores.items():
        assert entry["n_tp"] == int(((predictions["detector"] == name) & (predictions["outcome"] == "TP")).sum())
        assert 0.0 <= entry["com_velocity"]["side_accuracy"] <= 1.0


def test_the_run_draws_the_polar_figure_and_writes_the_section(whole_run) -> None:
    run = whole_run["dir"]
    assert (run / "lead_polar.png").stat().st_size > 10_000
    text = (run / "results.md").read_text(encoding="utf-8")
    assert "## By push direction" in text and "Fall direction at the declaration" in text
    assert "lead_polar.png" in text


@pytest.mark.parametrize("overrides,message", [
    (("+experiment=both", "dataset.direction=any"),
     "dataset.direction=any pushes from the side, but robot=biped4 is planar (sagittal plane only)"),
    (("+experiment=simulate", "robot=g1", "fault.direction=90"),
     "fault.direction=90: robot=g1 is planar and is pushed in its sagittal plane only (0 or 180)"),
    (("+experiment=both", "robot=g1_3d", "variability=randomized"),
     "variability=randomized varies the planar robot's links; the whole 3D robot robot.model=whole takes"),
    (("+experiment=both", "robot=g1_3d", "detectors=[cop_edge]"),
     "detectors: cop_edge reads ['cop_to_edge']"),
    (("+experiment=both", "robot=g1_3d", "features.names=[p_com_x]"),
     "features.names: ['p_com_x'] are not among a whole 3D robot's (robot.model=whole) features"),
    (("+experiment=both", "robot=g1", "robot.model=whole", "robot.name=icub"),
     "robot.model=whole simulates the whole robots ['g1', 'talos']"),
    (("+experiment=both", "robot=g1_3d", "dataset.direction=list"),
     "dataset.azimuths (degrees) go with dataset.direction=list"),
    (("+experiment=both", "robot=g1_3d", "fault.direction=nan"), "fault.direction must be a finite number"),
])
def test_what_a_robot_cannot_take_is_one_line_and_exit_2(overrides, message, monkeypatch, capsys, tmp_path) -> None:
    status, _, err = run_main(monkeypatch, capsys, tmp_path, *overrides, f"dataset.root={tmp_path / 'datasets'}")
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], err
    assert "Traceback" not in err and not (tmp_path / "datasets").exists()


def test_an_unknown_direction_is_refused_naming_the_choices(monkeypatch, capsys, tmp_path) -> None:
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=both", "robot=g1_3d",
                              "dataset.direction=sideways")
    assert (status, err.splitlines()) == (2, ["error: dataset.direction=sideways: Invalid value 'sideways', expected "
                                              "one of [forward, both, any, list]"])
