"""MuJoCo logs: falldet's data set draws simulated in MuJoCo, written as a log folder (docs/logs.md, docs/mujoco.md).

Trajectory ``i`` has exactly the fault, pre-push, robot variation and sensor-noise stream of
trajectory ``i`` of falldet's data set with the same ``dataset.*`` and ``variability.*``
(:func:`falldet.data.faults.sample_faults`, :func:`falldet.data.generate.draw_scenario`,
:func:`falldet.data.variability.draw_variation`). The folder holds

- ``logs.parquet``: ``trajectory_id``, ``t``, the measured columns (``sensors=realistic``), the
  true-state columns (``LOG_TRUE_STATE_COLUMNS``) and, for analysis, the rest of falldet's sample
  columns (torques, push force, contact mode): every ``SAMPLE_COLUMNS`` column is there. With
  measurements, each trajectory's leading rows that carry none yet (the sensors publish one sample
  late: the row at t = 0) are left out, as a robot's log would start with its first measurement;
- ``outcomes.parquet``: ``LOG_OUTCOME_COLUMNS`` first, then the rest of falldet's trajectories columns
  (magnitude, pre-push, heel and toe lift, seed, variation);
- ``config.yaml`` (the run's config) and ``manifest.json`` (source, seed, counts, MuJoCo version, wall time),
  ``report.txt`` (fall and lift fractions).

Each file is written to a temporary name and renamed; ``outcomes.parquet`` and the manifest last.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import delayed
from tqdm import tqdm

from falldet.checks import check_all
from falldet.data.faults import DatasetConfig, FaultDraw, sample_faults
from falldet.data.generate import data_report, draw_scenario, trajectory_row
from falldet.data.store import write_table_atomic, write_text_atomic
from falldet.data.variability import VariabilityConfig, apply_variation, draw_variation
from falldet.mujoco.config import MujocoConfig
from falldet.mujoco.model import require_mujoco
from falldet.mujoco.simulate import simulate_mujoco
from falldet.parallel import run_jobs
from falldet.robots.model import Robot
from falldet.schema import (
    LOG_INDEX_COLUMNS,
    LOG_OUTCOME_COLUMNS,
    LOG_TRUE_STATE_COLUMNS,
    MEASURED_COLUMNS,
    SAMPLE_COLUMNS,
    TRAJECTORY_COLUMNS,
)
from falldet.sim.config import ScenarioConfig

#: The columns of ``logs.parquet`` without measurements (``sensors=ideal``); with them, MEASURED_COLUMNS follow ``t``.
TRUE_LOG_COLUMNS: tuple[str, ...] = (
    *LOG_INDEX_COLUMNS, *LOG_TRUE_STATE_COLUMNS,
    *(c for c in SAMPLE_COLUMNS if c not in LOG_INDEX_COLUMNS and c not in LOG_TRUE_STATE_COLUMNS),
)
#: ``outcomes.parquet``: the log format's outcome columns, then the rest of falldet's trajectories table.
OUTCOMES_COLUMNS: tuple[str, ...] = (
    *LOG_OUTCOME_COLUMNS, *(c for c in TRAJECTORY_COLUMNS if c not in LOG_OUTCOME_COLUMNS),
)


def log_columns(measured: bool) -> list[str]:
    """``logs.parquet``'s columns: index, measured (if any), true state, the other sample columns."""
    columns = list(TRUE_LOG_COLUMNS)
    return columns[:2] + list(MEASURED_COLUMNS) + columns[2:] if measured else columns


def simulate_log(scenario: ScenarioConfig, dataset: DatasetConfig, draw: FaultDraw, robot: Robot,
                 variability: VariabilityConfig, settings: MujocoConfig) -> tuple[dict, pd.DataFrame]:
    """One data set draw in MuJoCo: its outcomes row and its log rows (with ``trajectory_id``).

    The scenario and variation are falldet's own for this draw; the controller believes the
    nominal model, as in falldet's data set. The ground stiffness scale has no MuJoCo counterpart.
    """
    variation = draw_variation(variability, scenario, dataset.seed, draw.trajectory_id)
    cfg, varied, q0 = apply_variation(draw_scenario(scenario, dataset, draw), robot, variation)
    traj = simulate_mujoco(cfg, varied, settings=settings, q0=q0, controller_robot=robot)
    samples = traj.samples
    samples.insert(0, "trajectory_id", draw.trajectory_id)
    return trajectory_row(cfg, traj, draw.trajectory_id, dataset.seed, variation), samples


def _simulate_chunk(scenario: ScenarioConfig, dataset: DatasetConfig, draws: list[FaultDraw],
                    variability: VariabilityConfig, settings: MujocoConfig) -> tuple[list[dict], pd.DataFrame]:
    robot = scenario.robot.load()
    rows, logs = [], []
    for draw in draws:
        row, samples = simulate_log(scenario, dataset, draw, robot, variability, settings)
        rows.append(row)
        logs.append(samples)
    return rows, pd.concat(logs, ignore_index=True)


def generate_logs(scenario: ScenarioConfig, dataset: DatasetConfig, directory: Path, config_yaml: str = "",
                  settings: MujocoConfig | None = None, variability: VariabilityConfig | None = None,
                  progress: bool = True) -> Path:
    """Simulate every draw of ``dataset`` in MuJoCo on the active parallel back end; write the log folder.

    Checks every config first (nothing is written on bad settings); chunks of ``dataset.chunk_size``
    trajectories are the parallel jobs.
    """
    mujoco = require_mujoco()
    settings = settings or MujocoConfig()
    variability = variability or VariabilityConfig()
    check_all(scenario, dataset, variability, settings)
    start = time.perf_counter()
    draws = sample_faults(dataset)
    chunks = [draws[i: i + dataset.chunk_size] for i in range(0, len(draws), dataset.chunk_size)]
    results = []
    with tqdm(total=len(draws), unit="traj", desc="simulating in MuJoCo", disable=not progress) as bar:
        for result in run_jobs(delayed(_simulate_chunk)(scenario, dataset, chunk, variability, settings)
                               for chunk in chunks):
            results.append(result)
            bar.update(len(result[0]))
    outcomes = pd.DataFrame([row for rows, _ in results for row in rows])[list(OUTCOMES_COLUMNS)]
    measured = scenario.sensors.kind == "realistic"
    logs = pd.concat([frame for _, frame in results], ignore_index=True)[log_columns(measured)]
    if measured:  # the rows before the first published measurement (NaN) are not part of a log
        logs = logs[np.isfinite(logs[list(MEASURED_COLUMNS)].to_numpy(dtype=float)).all(axis=1)]
        logs = logs.reset_index(drop=True)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    wall = time.perf_counter() - start
    write_table_atomic(logs, directory / "logs.parquet")
    write_text_atomic(config_yaml, directory / "config.yaml")
    write_text_atomic(data_report(outcomes), directory / "report.txt")
    write_table_atomic(outcomes, directory / "outcomes.parquet")
    manifest = {
        "source": "mujoco", "mujoco_version": mujoco.__version__, "robot": scenario.robot.name,
        "urdf": str(scenario.robot.urdf_path()), "dataset_seed": int(dataset.seed),
        "fault_types": [str(f) for f in dataset.fault_types], "n_per_fault": int(dataset.n_per_fault),
        "n_trajectories": len(outcomes), "n_samples": len(logs), "sensors": str(scenario.sensors.kind),
        "variability": str(variability.kind), "friction": float(scenario.plant.friction),
        "record_period": float(scenario.sim.record_period),
        "mujoco": {k: (str(v) if not isinstance(v, int | float | list) else v) for k, v in asdict(settings).items()},
        "wall_time_s": round(wall, 2),
    }
    write_text_atomic(json.dumps(manifest, indent=2) + "\n", directory / "manifest.json")
    return directory


__all__ = ["OUTCOMES_COLUMNS", "TRUE_LOG_COLUMNS", "generate_logs", "log_columns", "simulate_log"]
