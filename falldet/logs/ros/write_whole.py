"""ROS 2 bags of a whole 3D robot's log (:mod:`falldet.logs.whole_logs`), as its own drivers would write them, on the
topics of a kinematic map ``ros=NAME`` (docs/logs.md, "Whole robots"): every joint by its URDF name on the map's
JointState topics (each topic the joints its patterns match), the IMU of its link (orientation, rate and specific
force in the link's frame) and each foot's 6-axis sensor in its URDF frame, about that frame's origin.

Stamps: with ``ros.stamps=acquisition`` each message carries the time its measurement was taken, the log's
publication time less the sensors' delay, as a robot's drivers stamp their readings; with ``publication`` the
log's own ``t``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from falldet.errors import ConfigError, DatasetError
from falldet.logs.ros.check_map import topic_joints
from falldet.logs.ros.decode import NS
from falldet.logs.ros.rosbags_lib import rosbag2_module, typestore
from falldet.logs.ros.topic_map import RosMapConfig, Stamps
from falldet.logs.ros.write import STORAGES, BagSignals, write_messages
from falldet.logs.whole_logs import imu_columns, layout_of, wrench_columns


def whole_bag_signals(log: pd.DataFrame, cfg: RosMapConfig, *, delay: float = 0.0) -> BagSignals:
    """One trajectory of a whole robot's log in the map's topics; ``delay`` (s): the sensors' delay, taken off the
    stamps with ``ros.stamps=acquisition``."""
    if not cfg.kinematic:
        raise ConfigError(f"ros={cfg.name}: a whole robot's bags are written on a map read through its URDF "
                          "(ros.whole, ros.feet.kind=frames)")
    layout = layout_of(list(log.columns), "the log")
    if layout.imu_link != cfg.imu.link:
        raise ConfigError(f"ros.imu.link={cfg.imu.link}, but the log's IMU is on {layout.imu_link}")
    frames = tuple(s.frame for s in cfg.feet.wrenches)
    if frames != layout.frames:
        raise ConfigError(f"ros.feet.wrenches name the frames {list(frames)}, the log's sensors are "
                          f"{list(layout.frames)}")
    shift = delay if cfg.stamps == Stamps.acquisition else 0.0
    stamps = np.round((log["t"].to_numpy(dtype=float) - shift) * NS).astype(np.int64)
    if stamps.size == 0 or stamps[0] < 0 or np.any(np.diff(stamps) <= 0):
        raise DatasetError("a log's stamps must be >= 0 and strictly increasing to make a bag")
    names = list(layout.joints)
    groups = {topic: [names.index(j) for j in joints] for topic, joints in topic_joints(cfg, names).items()}
    imu = log[imu_columns(layout.imu_link)].to_numpy(dtype=float)
    velocities = log[[f"meas_v_{j}" for j in names]].to_numpy(dtype=float) if layout.rates else None
    wrenches = {s.topic: log[wrench_columns(s.frame)].to_numpy(dtype=float) for s in cfg.feet.wrenches}
    return BagSignals(stamps, names, log[[f"meas_q_{j}" for j in names]].to_numpy(dtype=float), velocities,
                      imu[:, :4], imu[:, 4:7], wrenches, imu[:, 7:10], joint_groups=groups)


def write_whole_bag(path: Path, log: pd.DataFrame, cfg: RosMapConfig, *, storage: str = "mcap",
                    delay: float = 0.0) -> Path:
    """One whole robot's trajectory (its log table) as a bag at ``path`` with the map's topics."""
    if storage not in STORAGES:
        raise ConfigError(f"export.storage must be one of {list(STORAGES)}, got {storage!r}")
    rosbag2 = rosbag2_module()
    ts = typestore()
    signals = whole_bag_signals(log, cfg, delay=delay)
    plugin = rosbag2.StoragePlugin.MCAP if storage == "mcap" else rosbag2.StoragePlugin.SQLITE3
    with rosbag2.Writer(path, version=9, storage_plugin=plugin) as writer:
        write_messages(writer, ts, cfg, signals)
    return path


__all__ = ["whole_bag_signals", "write_whole_bag"]
