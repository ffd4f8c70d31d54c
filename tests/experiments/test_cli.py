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


def fake_run(path: Path) -> Path:
    """A directory holding a run's ``.hydra/config.yaml`` (what a detect run there would overwrite)."""
    (path / ".hydra").mkdir(parents=True)
    (path / ".hydra" / "config.yaml").write_text("job: abrupt\n", encoding="utf-8")
    return path


@pytest.mark.parametrize(("job", "key", "sub", "relation"), [
    ("detect", "detect.model", "", "is"),
    ("detect", "detect.model", "out", "is inside"),
    ("detect", "detect.logs", "", "is"),
    ("animate", "animate.model", "models", "is inside"),
])
def test_a_run_never_writes_into_its_inputs(monkeypatch, capsys, tmp_path, job, key, sub, relation) -> None:
    """A run directory that is, or is inside, a saved run or the logs: one line, exit 2, nothing written."""
    run = fake_run(tmp_path / "run")
    before = sorted(p.relative_to(run) for p in run.rglob("*"))
    run_dir = run / sub if sub else run
    extra = ("detect.logs=somewhere", "detect.model=elsewhere") if job == "detect" else ()
    status, _, err = run_main(monkeypatch, capsys, tmp_path, f"+experiment={job}", *extra, f"{key}={run}",
                              f"hydra.run.dir={run_dir}")
    assert status == 2
    assert err.splitlines() == [f"error: hydra.run.dir={run_dir} {relation} {key}={run}, which the job reads: a run "
                                "never writes into its inputs; choose another hydra.run.dir"]
    assert sorted(p.relative_to(run) for p in run.rglob("*")) == before
    assert (run / ".hydra" / "config.yaml").read_text(encoding="utf-8") == "job: abrupt\n"


def test_a_run_never_writes_into_a_data_set(monkeypatch, capsys, tmp_path) -> None:
    """A run directory inside a data set directory of ``dataset.root``: one line, exit 2, nothing written."""
    dataset = tmp_path / "datasets" / "0123456789ab"
    (dataset / "chunks").mkdir(parents=True)
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=abrupt", f"dataset.root={dataset.parent}",
                              f"hydra.run.dir={dataset / 'run'}")
    assert status == 2
    assert err.splitlines() == [f"error: hydra.run.dir={dataset / 'run'} is inside dataset.root={dataset}, which the "
                                "job reads: a run never writes into its inputs; choose another hydra.run.dir"]
    assert [p.name for p in dataset.iterdir()] == ["chunks"]


def test_a_composed_input_is_checked_too(tmp_path) -> None:
    """The composed config is checked again before the job runs (an input set other than on the command line)."""
    from omegaconf import OmegaConf

    from falldet.run import check_run_dir

    run = fake_run(tmp_path / "run")
    cfg = OmegaConf.create({"job": "animate", "animate": {"model": str(run)}, "dataset": {"root": ""}})
    with pytest.raises(SystemExit) as info:
        check_run_dir(cfg, run / "x")
    assert info.value.code == 2
    check_run_dir(cfg, tmp_path / "elsewhere")  # clear: returns


def interrupted_job(cfg, run_dir, config_yaml) -> None:
    """A job the user stops with Ctrl-C."""
    raise KeyboardInterrupt


def test_ctrl_c_is_one_line_and_exit_status_130(monkeypatch, capsys, tmp_path) -> None:
    monkeypatch.setitem(JOBS, "simulate", f"{interrupted_job.__module__}:interrupted_job")
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=simulate")
    assert status == 130
    assert err.splitlines() == ["interrupted: nothing finished is lost; run the same command again to resume "
                                "(a data set resumes from its finished chunks)"]


def test_a_malformed_yaml_config_is_one_line(tmp_path) -> None:
    """A config file that is not valid YAML (a robot file of --config-dir): one line naming the file, exit 2, none of
    YAML's own lines or a traceback; Hydra's own compact reports of other composition errors are as they were."""
    (tmp_path / "conf" / "robot").mkdir(parents=True)
    bad = tmp_path / "conf" / "robot" / "mine.yaml"
    bad.write_text("name: [biped4\n")
    result = run_app(tmp_path, f"--config-dir={tmp_path / 'conf'}", "+experiment=simulate", "robot=mine")
    assert result.returncode == 2
    [line] = result.stderr.splitlines()
    assert line.startswith("error: a config file is not valid YAML: while parsing a flow sequence in ") and \
        str(bad) in line, line
    typo = run_app(tmp_path, "+experiment=simulate", "fault.magnitud=3")
    assert typo.returncode == 1 and typo.stderr.splitlines()[0] == "Could not override 'fault.magnitud'."
    assert typo.stderr.splitlines()[-1] == "Set the environment variable HYDRA_FULL_ERROR=1 for a complete stack trace."
