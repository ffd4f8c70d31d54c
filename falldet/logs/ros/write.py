"""ROS 2 bags out (docs/logs.md, "ROS 2 bags"): one trajectory of a log as a rosbag2 bag with a map's topics.

:func:`write_bag` is ``+experiment=export``'s writer (:mod:`falldet.experiments.runs.export_bags`) and the inverse
of :func:`~falldet.logs.ros.read.bag_table`: reading its bag back through the same map gives the log again. The
signals are first put in the map's frames (:func:`bag_signals`, :mod:`falldet.logs.ros.frames`), then written as
JointState, Imu and WrenchStamped messages with rosbags' writer and typestore.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from falldet.checks import check_all
from falldet.errors import ConfigError, DatasetError
from falldet.logs.ros.decode import NS
from falldet.logs.ros.frames import foot_to_sensor, pitch_to_quaternion, unit_axis, wrench_of_points
from falldet.logs.ros.rosbags_lib import rosbag2_module, typestore
from falldet.logs.ros.topic_map import IMU_TYPE, JOINT_STATE_TYPE, WRENCH_TYPE, FootSensors, RosMapConfig
from falldet.schema import LOG_OPTIONAL_MEASURED_COLUMNS

#: The storages a bag may be written in (``export.storage``).
STORAGES: tuple[str, ...] = ("sqlite3", "mcap")


@dataclass
class BagSignals:
    """What one bag's messages carry, row ``k`` stamped ``stamps[k]`` (ns): the JointState names, positions and
    velocities (None without joint rates), the IMU orientations ``(x, y, z, w)`` and angular velocities (IMU
    frame), and each force topic's ``(fx, fy, fz, tx, ty, tz)`` in its sensor's frame."""

    stamps: np.ndarray
    names: list[str]
    positions: np.ndarray
    velocities: np.ndarray | None
    quats: np.ndarray
    omega: np.ndarray
    sensor_wrenches: dict[str, np.ndarray]
    acceleration: np.ndarray | None = None  # the IMU's specific force (IMU frame, m/s^2); None: zeros
    #: JointState topic -> the indices of ``names`` it carries (joints published apart); None: all on the map's
    joint_groups: dict[str, list[int]] | None = None


def write_bag(path: Path, log_table: pd.DataFrame, cfg: RosMapConfig, *, storage: str,
              foot_points: tuple[float, float]) -> Path:
    """One trajectory's measured log (``t`` and the measured columns) as a bag at ``path`` with the map's topics,
    every message stamped (header and bag time) ``t`` in ns: the inverse of
    :func:`~falldet.logs.ros.read.bag_table`.

    Joint angles: each named joint at ``offset + planar / sign`` (both legs alike); the IMU orientation
    pitched about the world's y; force topics: a list's entries share its force equally, and a foot wrench is
    the two points' forces about the sensor (both feet alike), so reading the bag back gives the log's tangential
    forces split like the normal load.
    """
    if storage not in STORAGES:
        raise ConfigError(f"export.storage must be one of {list(STORAGES)}, got {storage!r}")
    check_all(cfg)
    rosbag2 = rosbag2_module()
    ts = typestore()
    signals = bag_signals(path, log_table, cfg, foot_points)
    plugin = rosbag2.StoragePlugin.MCAP if storage == "mcap" else rosbag2.StoragePlugin.SQLITE3
    with rosbag2.Writer(path, version=9, storage_plugin=plugin) as writer:
        write_messages(writer, ts, cfg, signals)
    return path


def bag_signals(path: Path, log_table: pd.DataFrame, cfg: RosMapConfig,
                foot_points: tuple[float, float]) -> BagSignals:
    """The log's signals in the map's names and frames; a DatasetError (naming ``path``) for times that are
    negative or not strictly increasing, which no bag's stamps can be."""
    stamps = np.round(log_table["t"].to_numpy(dtype=float) * NS).astype(np.int64)
    if np.any(np.diff(stamps) <= 0) or stamps.size == 0 or stamps[0] < 0:
        raise DatasetError(f"{path.name}: the log's times must be >= 0 and strictly increasing to make a bag")
    rates = all(c in log_table.columns for c in LOG_OPTIONAL_MEASURED_COLUMNS)
    names, positions, velocities = _joint_states(log_table, cfg, rates)
    quats = pitch_to_quaternion(log_table["meas_imu_pitch"].to_numpy(dtype=float) + cfg.imu.offset, cfg.imu.axis,
                                cfg.imu.up)
    omega = np.outer(log_table["meas_imu_rate"].to_numpy(dtype=float), unit_axis(cfg.imu.axis))
    return BagSignals(stamps, names, positions, velocities, quats, omega,
                      _sensor_wrenches(log_table, cfg, foot_points))


def _joint_states(log_table: pd.DataFrame, cfg: RosMapConfig,
                  rates: bool) -> tuple[list[str], np.ndarray, np.ndarray | None]:
    """``(names, positions (n, J), velocities (n, J) or None)``: each joint name of the map once, in the map's
    order, at ``offset + planar / sign`` (a name in two planar joints' lists takes the first's)."""
    names: list[str] = []
    position_of: list[tuple[str, float, float]] = []  # (column, sign, offset) per JointState name
    for joint, jmap in cfg.joint_maps().items():
        for name in jmap.names:
            if name not in names:
                names.append(name)
                position_of.append((joint, jmap.sign, jmap.offset))
    positions = np.column_stack([off + log_table[f"meas_{j}"].to_numpy(dtype=float) / s for j, s, off in position_of])
    velocities = (np.column_stack([log_table[f"meas_v_{j}"].to_numpy(dtype=float) / s for j, s, _ in position_of])
                  if rates else None)
    return names, positions, velocities


def _sensor_wrenches(log_table: pd.DataFrame, cfg: RosMapConfig,
                     foot_points: tuple[float, float]) -> dict[str, np.ndarray]:
    """Each force topic's readings in its sensor's frame: a list's entries share the heel's (toe's) force
    equally, each foot wrench is the two points' forces (shared equally) about its sensor."""
    points = log_table[["meas_f_heel_x", "meas_f_heel_z", "meas_f_toe_x", "meas_f_toe_z"]].to_numpy(dtype=float)
    sensor_wrenches: dict[str, np.ndarray] = {}
    feet = cfg.feet
    if feet.kind == FootSensors.points:
        for sensors, cols in ((feet.heel, slice(0, 2)), (feet.toe, slice(2, 4))):
            for s in sensors:
                share = points[:, cols] / len(sensors)
                sensor_wrenches[s.topic] = foot_to_sensor(np.column_stack([share, np.zeros(len(share))]), s)
    else:
        for s in feet.wrenches:
            sensor_wrenches[s.topic] = foot_to_sensor(wrench_of_points(points / len(feet.wrenches), s.position,
                                                                       *foot_points), s)
    return sensor_wrenches


def write_messages(writer: Any, ts: Any, cfg: RosMapConfig, signals: BagSignals) -> None:
    """The map's connections on ``writer`` (a rosbags Writer) and, per stamp, one message on each: the same
    header stamp and bag time, an empty frame id, zero covariances (and linear acceleration, unless given)."""
    types = ts.types
    header, stamp_t = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    quat_t, vec_t, wrench_t = (types["geometry_msgs/msg/Quaternion"], types["geometry_msgs/msg/Vector3"],
                               types["geometry_msgs/msg/Wrench"])
    zeros9 = np.zeros(9)
    groups = signals.joint_groups or {cfg.joint_states: list(range(len(signals.names)))}
    c_js = {topic: writer.add_connection(topic, JOINT_STATE_TYPE, typestore=ts) for topic in groups}
    group_names = {topic: [signals.names[i] for i in index] for topic, index in groups.items()}
    c_imu = writer.add_connection(cfg.imu.topic, IMU_TYPE, typestore=ts)
    c_f = {topic: writer.add_connection(topic, WRENCH_TYPE, typestore=ts) for topic in signals.sensor_wrenches}
    js_t, imu_t, ws_t = types[JOINT_STATE_TYPE], types[IMU_TYPE], types[WRENCH_TYPE]
    omega, velocities = signals.omega, signals.velocities
    accel = signals.acceleration if signals.acceleration is not None else np.zeros((len(signals.stamps), 3))
    for k, ns in enumerate(signals.stamps.tolist()):
        head = header(stamp=stamp_t(sec=ns // NS, nanosec=ns % NS), frame_id="")
        for topic, index in groups.items():
            js = js_t(header=head, name=group_names[topic], position=signals.positions[k, index],
                      velocity=velocities[k, index] if velocities is not None else np.zeros(0), effort=np.zeros(0))
            writer.write(c_js[topic], ns, ts.serialize_cdr(js, JOINT_STATE_TYPE))
        x, y, z, w = signals.quats[k]
        imu = imu_t(header=head, orientation=quat_t(x=x, y=y, z=z, w=w), orientation_covariance=zeros9,
                    angular_velocity=vec_t(x=omega[k, 0], y=omega[k, 1], z=omega[k, 2]),
                    angular_velocity_covariance=zeros9,
                    linear_acceleration=vec_t(x=accel[k, 0], y=accel[k, 1], z=accel[k, 2]),
                    linear_acceleration_covariance=zeros9)
        writer.write(c_imu, ns, ts.serialize_cdr(imu, IMU_TYPE))
        for topic, values in signals.sensor_wrenches.items():
            f = values[k]
            msg = ws_t(header=head, wrench=wrench_t(force=vec_t(x=f[0], y=f[1], z=f[2]),
                                                    torque=vec_t(x=f[3], y=f[4], z=f[5])))
            writer.write(c_f[topic], ns, ts.serialize_cdr(msg, WRENCH_TYPE))


__all__ = ["STORAGES", "BagSignals", "bag_signals", "write_bag", "write_messages"]
