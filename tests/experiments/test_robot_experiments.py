"""Every reduced robot through the experiments on its own ranges: its intermittent faults (the ranges that
``+experiment=calibrate`` proposes for them, conf/dataset/NAME.yaml) give both outcomes, where biped4's pushes
(324-896 N) would fell Talos, G1, iCub and Romeo nearly every time; and the multi-class detector runs on a
reduced robot end to end."""

from __future__ import annotations

import json

import pytest

from falldet.data.store import read_dataset
from falldet.experiments.app.jobs import job_runner
from falldet.robots.packaged import packaged_robots

REDUCED = [name for name in packaged_robots() if name != "biped4"]
QUICK = ("eval.n_folds=2", "eval.tlt_step=0.3", "dataset.chunk_size=6", "detectors=[threshold]")


def run(run_config, tmp_path, *overrides: str) -> tuple[dict, object]:
    cfg = run_config(*overrides, *QUICK)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    job_runner(cfg.job)(cfg, run_dir, "")
    (directory,) = [d for d in (tmp_path / "datasets").iterdir() if d.is_dir()]
    return json.loads((run_dir / "results.json").read_text()), read_dataset(directory)[0]


#: the two slowest to simulate (tens of seconds each on a loaded machine) run with the slow tests
INTERMITTENT = [pytest.param(name, marks=pytest.mark.slow) if name in ("g1", "romeo") else name for name in REDUCED]


@pytest.mark.parametrize("name", INTERMITTENT)
def test_intermittent_faults_on_a_reduced_robot_give_both_outcomes(run_config, tmp_path, name: str) -> None:
    results, trajectories = run(run_config, tmp_path, "+experiment=intermittent", f"robot={name}",
                                "dataset.n_per_fault=12")
    assert results["n_trajectories"] == 12 and results["fault_types"] == ["intermittent"]
    assert 0 < trajectories["fell"].sum() < 12, trajectories[["magnitude", "first_magnitude", "fell"]]
    fell = trajectories[trajectories["fell"]]
    assert (fell["t_fall"] > fell["onset"]).all()  # the first push alone never fells it


def test_multiclass_runs_on_a_reduced_robot(run_config, tmp_path) -> None:
    results, trajectories = run(run_config, tmp_path, "+experiment=multiclass", "robot=talos", "dataset.n_per_fault=20",
                                "dataset.t_final=8")
    assert set(trajectories["fault_type"]) == {"abrupt", "incipient"} and len(trajectories) == 40
    assert results["n_trajectories"] == 40
