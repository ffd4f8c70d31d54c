"""``+experiment=detect`` on a whole robot's recordings, through the CLI: bags written by the 3D simulation's export
(the G1's map: three JointState topics, the pelvis IMU by its link, the feet by their frames, stamped when
measured) and the same data set's log tables, stamped when published or when measured, give the model's own
evaluation's decisions; a map naming what the
URDF lacks, an IMU link not connected to the base or a wrench frame off the feet is one line and exit 2."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import WHOLE_REALISTIC
from helpers.cli import run_app, run_main

pytest.importorskip("rosbags")


@pytest.fixture(scope="module")
def recordings(whole_realistic_run, shared_datasets, tmp_path_factory) -> dict:
    """The training run's data set as the G1's bags (+experiment=export) and as whole-robot log tables (logs)."""
    base = tmp_path_factory.mktemp("whole_recordings")
    out = {}
    for job, folder in (("export", "bags"), ("logs", "logs")):
        result = run_app(base, f"+experiment={job}", *WHOLE_REALISTIC, f"dataset.root={shared_datasets}",
                         f"hydra.run.dir={base / job}")
        assert result.returncode == 0, result.stderr[-3000:]
        out[folder] = base / job / folder
    # the tables stamped when each measurement was taken, one sample (the sensors' delay) before its row's t
    out["acquired"] = base / "acquired"
    out["acquired"].mkdir()
    for table in out["logs"].glob("*.parquet"):
        frame = pd.read_parquet(table)
        if "t" in frame.columns:
            frame = frame.assign(t=frame["t"] - 0.03)
        frame.to_parquet(out["acquired"] / table.name, index=False)
    return out


def detect(tmp_path: Path, logs: Path, model: Path, detector: str, fold: int, *more: str) -> pd.DataFrame:
    result = run_app(tmp_path, "+experiment=detect", f"detect.logs={logs}", f"detect.model={model}",
                     f"detect.detector={detector}", f"detect.fold={fold}", "ros=g1_3d", *more,
                     f"hydra.run.dir={tmp_path / f'{logs.name}_{detector}_{fold}'}")
    assert result.returncode == 0, result.stderr[-3000:]
    assert re.search(r"^logs\s+0\.\d+", result.stdout, re.MULTILINE)  # scored with the bags' outcomes
    return pd.read_parquet(tmp_path / f"{logs.name}_{detector}_{fold}" / "declarations.parquet")


def paired(own: pd.DataFrame, declarations: pd.DataFrame) -> pd.DataFrame:
    """The run's decision of each window beside detect's at the same trajectory and window end."""
    key = declarations.assign(t_end=declarations["t"].round(6))[["trajectory_id", "t_end", "decision"]]
    return own.assign(t_end=own["t_end"].round(6)).merge(key, on=["trajectory_id", "t_end"], suffixes=("", "_logs"))


@pytest.mark.parametrize("detector", ["svm", "capture_point"])
def test_bags_and_tables_give_the_models_own_decisions(whole_realistic_run, recordings, tmp_path, detector) -> None:
    """Every window of the fold's test trajectories: detect's decision on the bags (stamped when measured), on the
    tables (stamped when published, as a data set's rows) and on the tables stamped when measured
    (``detect.stamps=acquisition``) is the training run's (decisions.parquet) within 1e-9, and each trajectory's
    declaration time its predictions'."""
    run = whole_realistic_run["dir"]
    own = pd.read_parquet(run / "decisions.parquet")
    own = own[(own["detector"] == detector) & (own["fold"] == 1)]
    predictions = pd.read_parquet(run / "predictions.parquet")
    predictions = predictions[(predictions["detector"] == detector) & (predictions["fold"] == 1)]
    for folder in ("bags", "logs", "acquired"):
        declarations = detect(tmp_path, recordings[folder], run, detector, 1,
                              *(("detect.stamps=acquisition",) if folder == "acquired" else ()))
        pairs = paired(own, declarations)
        assert len(pairs) == len(own) > 100, folder  # every window of the run's fold found
        np.testing.assert_allclose(pairs["decision_logs"], pairs["decision"], rtol=0, atol=1e-9, err_msg=folder)
        declared = declarations.groupby("trajectory_id")["t_declare"].first()
        mine = declared.reindex(predictions["trajectory_id"]).to_numpy()
        np.testing.assert_allclose(mine, predictions["t_declare"].to_numpy(), atol=1e-9, err_msg=folder)


@pytest.mark.parametrize(("overrides", "message"), [
    (("ros.imu.link=imu_in_pelvs",),
     "ros=g1_3d, ros.imu.link: g1_29dof_rev_1_0.urdf has no link or frame 'imu_in_pelvs'"),
    (("ros.joint_topics.0.joints=[left_hip_pitch_jnt]",),
     "ros=g1_3d, ros.joint_topics[0].joints: 'left_hip_pitch_jnt' matches no joint of g1_29dof_rev_1_0.urdf"),
    (("ros.imu.link=universe",), "ros=g1_3d, ros.imu.link: universe is fixed to the world in "
                                 "g1_29dof_rev_1_0.urdf, not connected to the robot's base"),
    (("ros.feet.wrenches.0.frame=left_knee_link",),
     "ros=g1_3d, ros.feet.wrenches: the left foot's sensor frame left_knee_link is off the feet: it moves with joint "
     "left_knee_joint, the left sole (left_ankle_roll_link) with left_ankle_roll_joint"),
    (("ros.imu.link=left_wrist_yaw_link", "ros.joint_topics=[{topic: /g1/legs/joint_states}]"),
     "the logs, the IMU: left_wrist_yaw_link is connected to the base through joints ['waist_yaw_joint', "
     "'waist_roll_joint', 'waist_pitch_joint', 'left_shoulder_pitch_joint'] that the recording does not carry, so "
     "the base's orientation cannot be read from it"),
])
def test_a_bad_map_is_one_line(whole_realistic_run, recordings, monkeypatch, capsys, tmp_path, overrides,
                               message) -> None:
    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=detect", "ros=g1_3d",
                                f"detect.logs={recordings['bags']}", f"detect.model={whole_realistic_run['dir']}",
                                *overrides)
    assert status == 2 and err.strip().splitlines() == [f"error: {message}"], err
    assert not list(tmp_path.rglob("declarations.parquet"))  # nothing written


@pytest.mark.parametrize(("overrides", "message"), [
    (("robot=talos", "ros=talos"), "ros=talos names a whole robot's topics and URDF frames; a planar robot's data set "
                                   "is written on a map of axes (ros=falldet, ros=talos_axes)"),
    (("robot=g1_3d", "ros=falldet"), "ros=falldet does not read the whole g1 through its URDF (ros.whole=''): use "
                                     "ros=g1_3d"),
])
def test_export_refuses_a_map_of_the_other_kind_before_simulating(monkeypatch, capsys, tmp_path, overrides,
                                                                  message) -> None:
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=export", "sensors=realistic", *overrides)
    assert status == 2 and err.strip().splitlines() == [f"error: {message}"], err
    assert not (tmp_path / "outputs" / "datasets").exists()  # nothing simulated
