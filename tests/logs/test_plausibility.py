"""Plausibility checks of log values (docs/logs.md, "Plausibility"), CSV header-first reading and the outcomes'
t_fall: each bad input is made here from a simulated standing log, and gives a warning or one line."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd
import pytest

from falldet.errors import DatasetError
from falldet.logs import plausibility
from falldet.logs.tables import check_logs, named_robot, read_logs, read_outcomes, samples_to_logs
from falldet.sim.blocks.sensors import SensorsConfig
from falldet.sim.config import ScenarioConfig
from falldet.sim.scenario import simulate

T = 0.03


def simulated(robot, sensing: str, tid: int, t_final: float) -> pd.DataFrame:
    """A log of biped4 standing then pushed (falldet's own, so plausible), with its robot column."""
    cfg = ScenarioConfig()
    cfg.sim.t_final = t_final
    cfg.fault.magnitude, cfg.fault.onset = 750.0, 1.0  # a fall: the joints sweep their range
    cfg.sensors = SensorsConfig(kind=sensing)
    return samples_to_logs(simulate(cfg, robot).samples.assign(trajectory_id=tid), sensing, robot="biped4")


@pytest.fixture(scope="module")
def good(robot) -> pd.DataFrame:
    return simulated(robot, "realistic", 7, 3.0)


def check(tmp_path, frame: pd.DataFrame, name: str = "log.parquet", sensing: str = "realistic") -> tuple[str, ...]:
    path = tmp_path / name
    frame.to_parquet(path, index=False) if path.suffix == ".parquet" else frame.to_csv(path, index=False)
    return check_logs(read_logs(path), sensing, T)


def refused(tmp_path, frame: pd.DataFrame, **kw) -> str:
    with pytest.raises(DatasetError) as info:
        check(tmp_path, frame, **kw)
    assert "\n" not in str(info.value)
    return str(info.value)


def warned(tmp_path, frame: pd.DataFrame, caplog, **kw) -> str:
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="falldet.logs"):
        check(tmp_path, frame, **kw)
    assert caplog.records, "expected a warning"
    return caplog.text


def test_a_valid_log_passes_without_a_warning(tmp_path, good, caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="falldet.logs"):
        check(tmp_path, good)
        check(tmp_path, good.drop(columns="robot"))
    assert not caplog.records


def test_joint_angles_in_degrees_or_flipped(tmp_path, good, caplog) -> None:
    degrees = good.assign(meas_knee=np.rad2deg(good["meas_knee"]))
    message = refused(tmp_path, degrees)
    assert "log log.parquet, trajectory 7, row" in message and "column meas_knee reaches" in message
    assert "beyond its limits [-2, 0.1]: degrees instead of radians?" in message
    flipped = good.assign(meas_knee=-good["meas_knee"])  # biped4's knee bends backwards: [-2, 0.1]
    text = warned(tmp_path, flipped, caplog)
    assert "column meas_knee reaches" in text and "a flipped sign?" in text
    # without a robot (no robot column), angles beyond +-pi still: degrees
    message = refused(tmp_path, good.drop(columns="robot").assign(meas_hip=np.rad2deg(good["meas_hip"])))
    assert "column meas_hip" in message and "[-3.142, 3.142]" in message


def test_forces_in_kn_flipped_or_negative(tmp_path, good, caplog) -> None:
    kn = good.assign(meas_f_heel_z=good["meas_f_heel_z"] / 1000, meas_f_toe_z=good["meas_f_toe_z"] / 1000)
    message = refused(tmp_path, kn)
    assert "trajectory 7, row 0: heel + toe normal force (meas_f_heel_z + meas_f_toe_z)" in message
    assert "times the robot's weight 735.8 N: kN instead of N?" in message
    flipped = good.assign(meas_f_heel_z=-good["meas_f_heel_z"], meas_f_toe_z=-good["meas_f_toe_z"])
    assert "a flipped sign?" in refused(tmp_path, flipped)
    toe = good.assign(meas_f_toe_z=-good["meas_f_toe_z"])
    text = warned(tmp_path, toe, caplog)
    assert "column meas_f_toe_z is" in text and "while standing" in text and "a flipped sign?" in text
    heavy = good.assign(meas_f_heel_z=good["meas_f_heel_z"] * 1.6, meas_f_toe_z=good["meas_f_toe_z"] * 1.6)
    assert "1.59 times the robot's weight 735.8 N: another robot's log" in warned(tmp_path, heavy, caplog)


def test_imu_pitch_against_the_joints(tmp_path, good, caplog) -> None:
    message = refused(tmp_path, good.assign(meas_imu_pitch=np.rad2deg(good["meas_imu_pitch"])))
    assert "column meas_imu_pitch reaches" in message and "degrees instead of radians?" in message
    message = refused(tmp_path, good.assign(meas_imu_pitch=good["meas_imu_pitch"] + 0.7))
    assert "trajectory 7, row 0: standing" in message and "put the foot at 0.692 rad, not flat" in message
    offset = good.assign(meas_imu_pitch=good["meas_imu_pitch"] + 0.35)
    assert "an IMU offset or axis" in warned(tmp_path, offset, caplog)
    message = refused(tmp_path, good.assign(meas_imu_pitch=np.rad2deg(good["meas_imu_pitch"] + 0.04)))
    assert "degrees instead of radians?" in message


def test_ideal_logs_are_checked_too(tmp_path, robot, caplog) -> None:
    log = simulated(robot, "ideal", 1, 2.5)
    with caplog.at_level(logging.WARNING, logger="falldet.logs"):
        check(tmp_path, log, sensing="ideal")
    assert not caplog.records
    message = refused(tmp_path, log.assign(ankle=np.rad2deg(log["ankle"]) + 30), sensing="ideal")
    assert "column ankle reaches" in message and "degrees instead of radians?" in message


def test_the_bounds_are_the_documented_ones() -> None:
    assert plausibility.ANGLE_WARN < plausibility.ANGLE_ERROR and plausibility.WEIGHT_WARN < plausibility.WEIGHT_ERROR
    assert plausibility.FOOT_WARN < plausibility.FOOT_ERROR
    assert named_robot("biped4") is not None and named_robot("no-such-robot") is None


# ----------------------------------------------------------------------------- reading
def test_a_csv_is_refused_from_its_header_and_read_by_its_columns(tmp_path, good, monkeypatch) -> None:
    path = tmp_path / "wide.csv"
    good.assign(extra="x" * 20).to_csv(path, index=False)
    calls = []
    real = pd.read_csv

    def spy(*args, **kw):
        calls.append(kw)
        return real(*args, **kw)

    monkeypatch.setattr(pd, "read_csv", spy)
    logs = read_logs(path)
    assert "extra" not in logs.samples.columns and calls[0].get("nrows") == 0 and "extra" not in calls[1]["usecols"]
    calls.clear()
    good.drop(columns=["meas_knee", "t"]).to_csv(path, index=False)
    with pytest.raises(DatasetError, match=r"wide.csv lacks columns \['t'\]"):
        read_logs(path)
    assert len(calls) == 1 and calls[0]["nrows"] == 0  # the body was never read
    calls.clear()
    good.drop(columns=["meas_knee"]).to_csv(path, index=False)
    with pytest.raises(DatasetError, match=r"either sensing: \['meas_knee'\] of sensors=realistic"):
        read_logs(path)
    assert len(calls) == 1


def test_an_outcomes_t_fall_that_is_text_is_one_line(tmp_path) -> None:
    path = tmp_path / "outcomes.csv"
    pd.DataFrame({"trajectory_id": [0, 1], "fault_type": "abrupt", "onset": 2.5, "fell": [True, False],
                  "t_fall": ["2.9 s", ""]}).to_csv(path, index=False)
    with pytest.raises(DatasetError) as info:
        read_outcomes(path)
    message = str(info.value)
    assert "\n" not in message
    assert message == (f"outcomes {path}: t_fall must be a number of seconds (empty or NaN when it did not fall), "
                       "got '2.9 s' for trajectory 0")


def test_equal_times_repeat_and_decreasing_ones_go_backwards(tmp_path, good) -> None:
    repeated = good.copy()
    repeated.loc[12, "t"] = repeated.loc[11, "t"]
    message = refused(tmp_path, repeated)
    assert "trajectory 7, row 12: time repeats (t = 0.36 s after 0.36 s)" in message and "np." not in message
    back = good.copy()
    back.loc[12, "t"] = 0.3
    assert "row 12: time goes backwards (t = 0.3 s after 0.36 s)" in refused(tmp_path, back)


def test_a_column_of_numbers_written_as_text_is_one_line(tmp_path, good) -> None:
    """Text that reads as numbers ('0.05') passed the finite-number check and reached the plausibility medians as
    a traceback; it is refused by name."""
    text = good.copy()
    text["meas_ankle"] = text["meas_ankle"].astype(str)
    message = refused(tmp_path, text)
    assert "column meas_ankle holds" in message and "not numbers" in message and "\n" not in message
