"""One trajectory as a one-row dataset (the ``simulate`` job)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from falldet.config import ScenarioConfig
from falldet.data.store import write_dataset
from falldet.scenario import Trajectory, fault_duration, simulate


def trajectory_row(cfg: ScenarioConfig, traj: Trajectory, trajectory_id: int = 0, seed: int = -1) -> dict:
    """The trajectories-table row of one simulated trajectory."""
    return {
        "trajectory_id": trajectory_id, "fault_type": cfg.fault.type, "magnitude": float(cfg.fault.magnitude),
        "onset": float(cfg.fault.onset), "duration": fault_duration(cfg.fault),
        "prepush_magnitude": float(cfg.prepush.magnitude), "fell": bool(traj.fell), "t_fall": float(traj.t_fall),
        "heel_lift": bool(traj.heel_lift), "toe_lift": bool(traj.toe_lift), "seed": int(seed),
    }


def simulate_to_dataset(cfg: ScenarioConfig, directory: Path, config_yaml: str) -> str:
    """Simulate, write the dataset directory, return the one-line summary."""
    traj = simulate(cfg)
    samples = traj.samples.copy()
    samples.insert(0, "trajectory_id", 0)
    write_dataset(directory, pd.DataFrame([trajectory_row(cfg, traj)]), samples, config_yaml)
    return f"{traj.summary_line()}  ->  {directory}"
