"""The job table: what ``+experiment=NAME`` runs, as ``"module:function"``, imported only when that job runs.

Every runner has one signature, ``run(cfg: RunConfig, run_dir: Path, config_yaml: str)``, so a new job is one
line here and one function in :mod:`falldet.experiments.runs`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

from falldet.experiments.app.config import RunConfig

Runner = Callable[[RunConfig, Path, str], object]

_RUNS = "falldet.experiments.runs"
_EXPERIMENT = f"{_RUNS}.pipeline:run_experiment"
#: ``+experiment=NAME`` -> the runner it starts (module:function).
JOBS: dict[str, str] = {
    "simulate": f"{_RUNS}.simulate:run_simulate",
    "dataset": f"{_RUNS}.simulate:run_dataset",
    "calibrate": f"{_RUNS}.calibrate:run_calibrate",
    "abrupt": _EXPERIMENT,
    "incipient": _EXPERIMENT,
    "both": _EXPERIMENT,
    "intermittent": _EXPERIMENT,
    "all": _EXPERIMENT,
    "tradeoff": f"{_RUNS}.tradeoff:run_tradeoff",
    "animate": f"{_RUNS}.animate:run_animate",
    "multiclass": f"{_RUNS}.multiclass:run_multiclass",
    "reduce": f"{_RUNS}.reduce:run_reduce",
    "detect": f"{_RUNS}.detect:run_detect",
    "logs": f"{_RUNS}.export_logs:run_export_logs",
    "export": f"{_RUNS}.export_bags:run_export_bags",
    "mujoco_logs": f"{_RUNS}.mujoco_logs:run_mujoco_logs",
    "mujoco_calibrate": f"{_RUNS}.calibrate:run_mujoco_calibrate",
    "transfer": f"{_RUNS}.transfer:run_transfer",
    "push3d": f"{_RUNS}.humanoid3d:run_push3d",
    "calibrate3d": f"{_RUNS}.humanoid3d:run_calibrate3d",
}


def job_runner(name: str) -> Runner:
    """The runner of job ``name`` (a KeyError for an unknown job: the CLI checks names against JOBS first)."""
    module, _, function = JOBS[name].partition(":")
    return getattr(importlib.import_module(module), function)


def run_job(cfg: RunConfig, run_dir: Path, config_yaml: str) -> None:
    """Run ``cfg.job`` inside the ``parallel.*`` back end, entered once for every fan-out of the job."""
    from falldet.parallel import parallel_backend

    with parallel_backend(cfg.parallel):
        job_runner(cfg.job)(cfg, run_dir, config_yaml)
