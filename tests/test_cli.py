"""The Hydra app as a user runs it: a subprocess in a fresh working directory."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from falldet.data.store import read_dataset
from falldet.schema import SAMPLES_COLUMNS, TRAJECTORY_COLUMNS


def run_app(tmp_path: Path, *overrides: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "falldet.run", *overrides], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)


def test_simulate_writes_a_one_trajectory_dataset(tmp_path) -> None:
    result = run_app(tmp_path, "+experiment=simulate", "fault.magnitude=1500", "fault.onset=0.5",
                     "sim.t_final=4", "sim.record_period=0.01", "plant.contact=rigid")
    assert result.returncode == 0, result.stderr
    line = result.stdout.strip().splitlines()[-1]
    assert line.startswith("fell=True t_fall=") and "heel_lift=" in line and "toe_lift=" in line
    [dataset] = list((tmp_path / "outputs" / "simulate").glob("*/dataset"))
    trajectories, samples = read_dataset(dataset)
    assert list(trajectories.columns) == list(TRAJECTORY_COLUMNS)
    assert list(samples.columns) == list(SAMPLES_COLUMNS)
    row = trajectories.iloc[0]
    assert row.fell and row.magnitude == 1500 and row.duration == pytest.approx(0.075)
    assert samples["t"].diff().dropna().round(6).eq(0.01).all()  # the recording period override
    assert samples["t"].iloc[-1] <= row.t_fall  # recording stops at the fall
    assert samples["f_ext_x"].max() == 1500
    assert (dataset / "config.yaml").read_text().count("magnitude: 1500") == 1
    assert (dataset.parent / ".hydra" / "config.yaml").is_file()


def test_incipient_compliant_no_fault(tmp_path) -> None:
    result = run_app(tmp_path, "+experiment=simulate", "fault.type=incipient", "fault.magnitude=20",
                     "fault.onset=0.2", "fault.duration=0.5", "prepush.magnitude=30", "plant.contact=compliant",
                     "sim.t_final=1.0")
    assert result.returncode == 0, result.stderr
    [dataset] = list((tmp_path / "outputs" / "simulate").glob("*/dataset"))
    trajectories = pd.read_parquet(dataset / "trajectories.parquet")
    assert trajectories.iloc[0].duration == 0.5 and trajectories.iloc[0].prepush_magnitude == 30


@pytest.mark.parametrize(("override", "message"), [
    ("fault.magnitud=3", "Key 'magnitud' not in 'FaultConfig'"),
    ("fault.duration=-1", "fault.duration must be >= 0, got -1.0"),
    ("controller.torque_limit=[0,100,100]", "controller.torque_limit must be > 0"),
    ("robot.urdf=/nonexistent/robot.urdf", "URDF file not found: /nonexistent/robot.urdf"),
    ("fault.type=sideways", "fault.type must be one of"),
    ("sim.t_final=-2", "sim.t_final must be > 0"),
])
def test_bad_config_is_a_clear_error(tmp_path, override, message) -> None:
    result = run_app(tmp_path, "+experiment=simulate", override)
    assert result.returncode != 0
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_no_experiment_says_what_to_do(tmp_path) -> None:
    result = run_app(tmp_path)
    assert result.returncode != 0 and "+experiment=NAME" in result.stderr
