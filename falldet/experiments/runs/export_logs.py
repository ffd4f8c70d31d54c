"""``+experiment=logs``: a falldet data set written as logs (docs/logs.md), to see what a log looks like or to feed
``+experiment=detect``.

The data set of the config (``dataset.*``, ``sensors=...``; generated when missing) becomes
``logs/`` in the run directory: per trajectory (``logs.per_trajectory``) or in one table, as
Parquet or CSV (``logs.format``), with the columns a model of the data set's sensing reads
(:func:`falldet.logs.tables.samples_to_logs`) and ``outcomes.<format>`` beside them. Every
file is written atomically.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from falldet.data.store import write_table_atomic, write_text_atomic
from falldet.errors import ConfigError
from falldet.experiments.app.config import RunConfig
from falldet.logs.tables import LOG_SUFFIXES, outcomes_of, samples_to_logs
from falldet.schema import LOG_OPTIONAL_MEASURED_COLUMNS


def write_log(frame: pd.DataFrame, path: Path) -> None:
    """One table, Parquet or CSV by its suffix, atomically."""
    if path.suffix == ".parquet":
        write_table_atomic(frame, path)
    else:
        write_text_atomic(frame.to_csv(index=False), path)


def _whole_logs(cfg: RunConfig, samples: pd.DataFrame, robot: str) -> pd.DataFrame:
    """A whole robot's data set in the whole robots' log format (:mod:`falldet.logs.whole_logs`): the feet's
    sensors in their soles' links' frames (the Talos's ankle sensors on leg_*_6_link)."""
    from falldet.experiments.runs.pipeline import whole_kinematics
    from falldet.logs.whole_logs import samples_to_whole_logs

    if str(cfg.sensors.kind) != "realistic":
        raise ConfigError("a whole robot's logs are what it measures: add sensors=realistic")
    kin = whole_kinematics(str(cfg.robot.name))
    logs = samples_to_whole_logs(samples, kin, (kin.body.soles[0].link, kin.body.soles[1].link), robot=robot)
    if cfg.logs.drop_rates:
        logs = logs.drop(columns=[c for c in logs.columns if c.startswith("meas_v_")])
    return logs


def run_export_logs(cfg: RunConfig, run_dir: Path, config_yaml: str = "") -> Path:
    """The ``logs`` job: the data set as logs in ``run_dir/logs``; returns that folder."""
    from falldet.data.generate import generate_dataset
    from falldet.data.store import read_dataset

    suffix = f".{cfg.logs.format}"
    if suffix not in LOG_SUFFIXES:
        raise ConfigError(f"logs.format must be one of {[s[1:] for s in LOG_SUFFIXES]}, got {cfg.logs.format!r}")
    from falldet.experiments.runs.pipeline import simulate_function

    directory = generate_dataset(cfg.scenario(), cfg.dataset, config_yaml, variability=cfg.variability,
                                 simulate_fn=simulate_function(cfg))
    trajectories, samples = read_dataset(directory)
    robot = cfg.robot.name if not cfg.robot.urdf else cfg.robot.load().model.name
    if cfg.robot.whole:
        logs = _whole_logs(cfg, samples, str(robot))
    else:
        logs = samples_to_logs(samples, str(cfg.sensors.kind), robot=robot)
        if cfg.logs.drop_rates:
            logs = logs.drop(columns=[c for c in LOG_OPTIONAL_MEASURED_COLUMNS if c in logs.columns])
    folder = Path(run_dir) / "logs"
    folder.mkdir(parents=True, exist_ok=True)
    if cfg.logs.per_trajectory:
        for tid, log in logs.groupby("trajectory_id", sort=True):
            write_log(log, folder / f"trajectory_{tid:05d}{suffix}")
    else:
        write_log(logs, folder / f"logs{suffix}")
    write_log(outcomes_of(trajectories), folder / f"outcomes{suffix}")
    print(f"{len(trajectories)} trajectories of {directory.resolve()} as {cfg.sensors.kind}-sensing logs "
          f"({len(logs)} samples, columns {list(logs.columns)})")
    print(f"logs: {folder.resolve()}")
    return folder


__all__ = ["run_export_logs", "write_log"]
