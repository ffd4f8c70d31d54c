"""ROS 2 bags of a whole 3D robot's measured trajectory, as its own drivers would write them: one JointState with
every joint by its URDF name, the IMU of its link (orientation, rate and specific force in the IMU's frame) and each
foot's 6-axis sensor in its foot link's frame, about that link's origin (the Talos's ankle sensors on
``leg_*_6_link``), on the topics of a map ``ros=NAME`` (docs/robots3d.md).

Rows before the first published measurement (``sensors.delay``) carry the first measurement, so the bag's first
message is at the trajectory's ``t = 0`` (a map's ``time_origin: first`` then keeps the data set's times).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from falldet.errors import ConfigError, DatasetError
from falldet.logs.ros.decode import NS
from falldet.logs.ros.rosbags_lib import rosbag2_module, typestore
from falldet.logs.ros.topic_map import FootSensors, RosMapConfig
from falldet.logs.ros.write import STORAGES, BagSignals, write_messages
from falldet.robots.whole import WholeBody
from falldet.schema import FEET


def whole_bag_signals(samples: pd.DataFrame, body: WholeBody, cfg: RosMapConfig) -> BagSignals:
    """One trajectory's measured columns in the bag's names and frames (module doc)."""
    if cfg.feet.kind != FootSensors.wrench or len(cfg.feet.wrenches) != len(FEET):
        raise ConfigError(f"ros={cfg.name}: a whole robot's bags carry one 6-axis wrench topic per foot (feet.kind="
                          "wrench, left then right)")
    measured = samples[[c for c in samples.columns if c.startswith("meas_")]].bfill()
    if measured.isna().any().any():
        raise DatasetError("a trajectory without a measured sample cannot make a bag")
    stamps = np.round(samples["t"].to_numpy(dtype=float) * NS).astype(np.int64)
    names = [c[len("meas_q_"):] for c in measured.columns if c.startswith("meas_q_")]
    wrenches = {}
    for foot, sole, sensor in zip(FEET, body.soles, cfg.feet.wrenches, strict=True):
        force = measured[[f"meas_{foot}_f{a}" for a in "xyz"]].to_numpy(dtype=float)
        moment = measured[[f"meas_{foot}_m{a}" for a in "xyz"]].to_numpy(dtype=float)
        moment = moment + np.cross(np.asarray(sole.centre), force)  # about the foot link's origin
        wrenches[sensor.topic] = sensor.sign * np.column_stack([force, moment])
    return BagSignals(stamps, names, measured[[f"meas_q_{n}" for n in names]].to_numpy(dtype=float),
                      measured[[f"meas_v_{n}" for n in names]].to_numpy(dtype=float),
                      measured[[f"meas_imu_q{a}" for a in "xyzw"]].to_numpy(dtype=float),
                      measured[[f"meas_imu_w{a}" for a in "xyz"]].to_numpy(dtype=float), wrenches,
                      measured[[f"meas_imu_a{a}" for a in "xyz"]].to_numpy(dtype=float))


def write_whole_bag(path: Path, samples: pd.DataFrame, body: WholeBody, cfg: RosMapConfig, *,
                    storage: str = "mcap") -> Path:
    """One whole robot's trajectory as a bag at ``path`` with the map's topics, stamped with its rows' ``t``."""
    if storage not in STORAGES:
        raise ConfigError(f"export.storage must be one of {list(STORAGES)}, got {storage!r}")
    rosbag2 = rosbag2_module()
    ts = typestore()
    signals = whole_bag_signals(samples, body, cfg)
    plugin = rosbag2.StoragePlugin.MCAP if storage == "mcap" else rosbag2.StoragePlugin.SQLITE3
    with rosbag2.Writer(path, version=9, storage_plugin=plugin) as writer:
        write_messages(writer, ts, cfg, signals)
    return path


__all__ = ["whole_bag_signals", "write_whole_bag"]
