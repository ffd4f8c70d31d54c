"""The Hydra entry point: one end-to-end smoke test as a user runs it (a subprocess in a fresh working directory),
and ``main`` in-process for how it reports errors. The config itself is tested in-process in test_config.py.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from helpers.cli import run_main

from falldet.data.store import read_dataset
from falldet.experiments.app.jobs import JOBS
from falldet.schema import SAMPLES_COLUMNS, TRAJECTORY_COLUMNS


def run_app(tmp_path: Path, *overrides: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "falldet.run", *overrides], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)


def test_cli_smoke(tmp_path) -> None:
    """``+experiment=simulate`` end to end; a bad setting is one line on stderr and exit status 2."""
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
    bad = run_app(tmp_path, "+experiment=simulate", "fault.duration=-1")
    assert bad.returncode == 2
    assert bad.stderr.splitlines() == ["error: fault.duration must be >= 0, got -1.0"]


def test_no_experiment_says_what_to_do(monkeypatch, capsys, tmp_path) -> None:
    status, _, err = run_main(monkeypatch, capsys, tmp_path)
    assert status == 2
    assert err.splitlines() == [f"error: choose an experiment: +experiment=NAME with NAME one of {sorted(JOBS)}"]


def test_bad_input_is_one_line_and_exit_status_2(monkeypatch, capsys, tmp_path) -> None:
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=simulate",
                              "robot.urdf=/nonexistent/robot.urdf")
    assert status == 2
    assert err.splitlines() == ["error: URDF file not found: /nonexistent/robot.urdf"]


def broken_job(cfg, run_dir, config_yaml) -> None:
    """A job with a bug (the job table names it by module:function)."""
    raise RuntimeError("a bug in a job")


def test_a_bug_keeps_its_traceback(monkeypatch, capsys, tmp_path) -> None:
    """Any exception that is not a FalldetError is not turned into a one-line message."""
    monkeypatch.setitem(JOBS, "simulate", f"{broken_job.__module__}:broken_job")
    with pytest.raises(RuntimeError, match="a bug in a job") as info:
        run_main(monkeypatch, capsys, tmp_path, "+experiment=simulate")
    assert info.traceback[-1].name == "broken_job"  # the traceback reaches the frame that raised
    assert "error:" not in capsys.readouterr().err


@pytest.mark.parametrize(("override", "line"), [
    ("fault.magnitude=nan", "error: fault.magnitude must be a finite number, got nan"),
    ("fault.onset=inf", "error: fault.onset must be a finite number, got inf"),
    ("sim.t_final=nan", "error: sim.t_final must be a finite number, got nan"),
    ("dataset.abrupt.magnitude=[300,-inf]", "error: dataset.abrupt.magnitude[1] must be a finite number, got -inf"),
])
def test_nan_and_infinity_are_refused(monkeypatch, capsys, tmp_path, override, line) -> None:
    """A NaN or infinite float setting is one line and exit status 2, before anything runs or is written."""
    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=simulate", override)
    assert (status, err.splitlines()) == (2, [line])
    assert "fell=" not in out


def test_an_unknown_robot_is_one_line_naming_the_packaged_ones(monkeypatch, capsys, tmp_path) -> None:
    from falldet.robots.packaged import packaged_robots

    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=simulate", "robot.name=atlas")
    assert status == 2
    assert err.splitlines() == [f"error: robot.name: unknown robot 'atlas'; packaged: {packaged_robots()} "
                                "(or robot.urdf=PATH)"]
    assert "biped4" in packaged_robots()
