"""``+experiment=export``: a falldet data set written as ROS 2 bags (docs/logs.md, "ROS 2 bags"), one per trajectory,
with the topics of the map ``ros=NAME`` (falldet's own by default), to see what a bag should hold and to feed
``+experiment=detect detect.logs=<run dir>/bags``.

The data set of the config (``dataset.*`` with ``sensors=realistic``; generated when missing) becomes
``bags/trajectory_NNNNN/`` in the run directory (``export.storage=mcap|sqlite3``), holding the measured signals
of :func:`falldet.logs.tables.samples_to_logs` (joint rates included), every message stamped with its row's ``t``;
``outcomes.parquet`` beside them. Each bag is written under a temporary name and renamed when complete.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from falldet.checks import check_all
from falldet.data.store import write_table_atomic
from falldet.errors import ConfigError
from falldet.experiments.app.config import RunConfig
from falldet.logs.tables import outcomes_of, samples_to_logs
from falldet.schema import MEASURED_COLUMNS, TRAJECTORY_3D_COLUMNS


def run_export_bags(cfg: RunConfig, run_dir: Path, config_yaml: str = "") -> Path:
    """The ``export`` job: the data set as bags in ``run_dir/bags``; returns that folder."""
    from falldet.data.generate import generate_dataset
    from falldet.data.store import read_dataset
    from falldet.logs.ros.write import write_bag

    check_all(cfg.ros)
    ros = cfg.ros
    if cfg.robot.whole and (not ros.kinematic or ros.whole != cfg.robot.name):
        raise ConfigError(f"ros={ros.name} does not read the whole {cfg.robot.name} through its URDF (ros.whole="
                          f"{ros.whole!r}): use ros={cfg.robot.name}_3d")
    if cfg.ros.kinematic and not cfg.robot.whole:
        raise ConfigError(f"ros={cfg.ros.name} names a whole robot's topics and URDF frames; a planar robot's data set "
                          "is written on a map of axes (ros=falldet, ros=talos_axes)")
    if str(cfg.sensors.kind) != "realistic":
        raise ConfigError("+experiment=export writes the measured signals of sensors=realistic: add sensors=realistic")
    from falldet.experiments.runs.pipeline import simulate_function

    directory = generate_dataset(cfg.scenario(), cfg.dataset, config_yaml, variability=cfg.variability,
                                 simulate_fn=simulate_function(cfg))
    trajectories, samples = read_dataset(directory)
    if cfg.robot.whole:
        return _export_whole(cfg, Path(run_dir) / "bags", directory, trajectories, samples)
    missing = [c for c in MEASURED_COLUMNS if c not in samples.columns]
    if missing:
        raise ConfigError(f"the data set {directory} has no measured columns {missing[:3]}...: use sensors=realistic")
    heel, toe = cfg.robot.load().foot_points()
    logs = samples_to_logs(samples, "realistic")
    folder = Path(run_dir) / "bags"
    storage = str(cfg.export.storage)
    _write_bags(folder, logs, lambda path, log: write_bag(path, log, cfg.ros, storage=storage,
                                                          foot_points=(float(heel[0]), float(toe[0]))))
    write_table_atomic(outcomes_of(trajectories), folder / "outcomes.parquet")
    topics = [cfg.ros.joint_states, cfg.ros.imu.topic, *(s.topic for s in cfg.ros.force_sensors())]
    print(f"{len(trajectories)} trajectories of {directory.resolve()} as {storage} bags of map ros={cfg.ros.name} "
          f"({len(logs)} samples a topic, topics {topics})")
    print(f"bags: {folder.resolve()}")
    return folder


def _write_bags(folder: Path, logs: pd.DataFrame, write: Callable[[Path, pd.DataFrame], Path]) -> None:
    """One bag per trajectory of ``logs`` in ``folder``, each written under ``.partial/`` and moved in place."""
    folder.mkdir(parents=True, exist_ok=True)
    staging = folder / ".partial"  # a bag is written here (its storage file named after it), then moved in place
    for tid, log in tqdm(logs.groupby("trajectory_id", sort=True), desc="bags", unit="bag"):
        target = folder / f"trajectory_{tid:05d}"
        partial = staging / target.name
        for stale in (partial, target):
            if stale.exists():
                shutil.rmtree(stale)
        staging.mkdir(exist_ok=True)
        write(partial, log)
        partial.rename(target)
    shutil.rmtree(staging, ignore_errors=True)


def _export_whole(cfg: RunConfig, folder: Path, directory: Path, trajectories: pd.DataFrame,
                  samples: pd.DataFrame) -> Path:
    """A whole robot's data set as its drivers' bags (:mod:`falldet.logs.ros.write_whole`) on a map read through
    its URDF, the map's names checked against it first; outcomes.parquet keeps the push and fall azimuths."""
    from falldet.experiments.runs.pipeline import whole_kinematics
    from falldet.logs.ros.check_map import check_map_names
    from falldet.logs.ros.write_whole import write_whole_bag
    from falldet.logs.whole_logs import samples_to_whole_logs

    ros = cfg.ros
    kin = whole_kinematics(str(cfg.robot.name))
    check_map_names(ros, kin)
    logs = samples_to_whole_logs(samples, kin, tuple(s.frame for s in ros.feet.wrenches))
    storage, delay = str(cfg.export.storage), int(cfg.sensors.delay) * float(cfg.sensors.period)
    _write_bags(folder, logs, lambda path, log: write_whole_bag(path, log, ros, storage=storage, delay=delay))
    outcomes = outcomes_of(trajectories).merge(trajectories[["trajectory_id", *TRAJECTORY_3D_COLUMNS]],
                                               on="trajectory_id")
    write_table_atomic(outcomes, folder / "outcomes.parquet")
    print(f"{len(trajectories)} trajectories of the whole {cfg.robot.name} ({directory.resolve()}) as {storage} "
          f"bags of map ros={ros.name} (stamps: {ros.stamps})")
    print(f"bags: {folder.resolve()}")
    return folder


__all__ = ["run_export_bags"]
