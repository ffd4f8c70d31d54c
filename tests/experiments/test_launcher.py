"""Sweeps through Hydra's submitit launcher: a real two-point multirun with ``hydra/launcher=submitit_local``
(subprocess, a tiny experiment) and the packaged ``hydra/launcher=slurm`` config composing onto submitit's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import hydra_plugins.hydra_submitit_launcher  # noqa: F401  (the test extra: a missing one fails, never skips)
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from falldet import CONF_DIR
from falldet.experiments.app.config import register_configs

TINY_EXPERIMENT = ("+experiment=abrupt", "dataset.n_per_fault=12", "dataset.chunk_size=6", "dataset.t_final=6.0",
                   "dataset.fault_types=[abrupt]", "fault_types=[abrupt]", "eval.n_folds=2", "parallel.n_jobs=1",
                   "detectors=[threshold,ward]")


@pytest.mark.slow  # minutes: a whole experiment per back end / launcher
def test_two_point_multirun_with_submitit_local(tmp_path) -> None:
    sweep = tmp_path / "sweep"
    args = [sys.executable, "-m", "falldet.run", "-m", *TINY_EXPERIMENT, f"dataset.root={tmp_path / 'datasets'}",
            "eval.training_lead_time=0.3,0.6", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5",
            f"hydra.sweep.dir={sweep}"]
    result = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=400,
                            env={**os.environ, "HYDRA_FULL_ERROR": "1"})
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    results = {job: json.loads((sweep / job / "results.json").read_text()) for job in ("0", "1")}
    tlts = {job: r["detectors"]["ward"]["config"]["training_lead_time"] for job, r in results.items()}
    assert tlts == {"0": 0.3, "1": 0.6}
    assert results["0"]["dataset"] == results["1"]["dataset"]  # one data set for both jobs (shared cache)
    assert len(list((tmp_path / "datasets").iterdir())) == 1
    assert list(sweep.glob(".submitit/*/*_result.pkl"))  # the jobs really ran through submitit
    summary = pd.read_csv(sweep / "sweep_summary.csv")  # the sweep callback ran under the launcher too
    assert sorted(summary["job"].astype(str).unique()) == ["0", "1"]
    assert set(summary["detector"]) == {"threshold", "ward"}


def test_packaged_slurm_launcher_composes_onto_submitit_slurm() -> None:
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose(config_name="config", overrides=["+experiment=abrupt", "hydra/launcher=slurm",
                                                       "hydra.launcher.partition=cpu"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (launcher.partition, launcher.cpus_per_task, launcher.mem_gb, launcher.timeout_min) == ("cpu", 2, 8, 120)
    assert Path(CONF_DIR, "hydra", "launcher", "slurm.yaml").read_text().count("#") > 10  # documented
