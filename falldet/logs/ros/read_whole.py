"""A whole robot's bags in (docs/logs.md, "Whole robots"): the topics of a map read through the robot's URDF
(``ros.whole``) as a whole robot's log table (:mod:`falldet.logs.whole_logs`).

Every joint comes by its name from the map's JointState topics (legs, arms, torso may publish apart, each at its
own stamps; a joint on two topics is refused), the IMU's orientation, rate and specific force from its topic,
labelled with the map's link, and each foot's wrench from its topic, labelled with the map's frame. The topics
are checked and merged on one clock as any bag's (:func:`falldet.logs.ros.read.merged_clock`: a causal hold, no
message read before its stamp); whether the names fit the URDF is checked with the robot's kinematics when the
log is read for a model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from falldet.errors import DatasetError
from falldet.logs.ros.decode import Stream, imu_stream, joint_streams, wrench_stream
from falldet.logs.ros.read import merged_clock, read_raw
from falldet.logs.ros.topic_map import RosMapConfig
from falldet.logs.whole_logs import imu_columns, wrench_columns


def joints_by_name(bag: str, raws: dict[str, list[bytes]], cfg: RosMapConfig) -> tuple[dict[str, Stream], bool]:
    """Every joint of the map's JointState topics, by name, and whether every message carried velocities."""
    joints: dict[str, Stream] = {}
    owner: dict[str, str] = {}
    rates = True
    for topic in cfg.joint_state_topics():
        streams, with_rates = joint_streams(raws[topic], topic, None)
        rates &= with_rates
        for name, stream in streams.items():
            if name in joints:
                raise DatasetError(f"bag {bag}: joint {name} is published on two JointState topics, {owner[name]} "
                                   f"and {topic}; each joint on one")
            joints[name], owner[name] = stream, topic
    return joints, rates


def whole_bag_table(bag: Path, cfg: RosMapConfig, *, period: float) -> pd.DataFrame:
    """One bag as a whole robot's log table: ``t`` (s), ``meas_q_<joint>`` (``meas_v_<joint>`` when every message
    has velocities and ``ros.velocities``), the IMU's and the feet's columns, one row per merged instant."""
    raws = read_raw(bag, cfg)
    try:  # the decoders name topic and message; the bag is named here
        joints, rates = joints_by_name(bag.name, raws, cfg)
        imu = imu_stream(raws[cfg.imu.topic], cfg.imu.topic)
        feet = [wrench_stream(raws[s.topic], s.topic) for s in cfg.feet.wrenches]
    except DatasetError as exc:
        if str(exc).startswith(f"bag {bag.name}"):
            raise
        raise DatasetError(f"bag {bag.name}, {exc}") from None
    rates = rates and cfg.velocities
    t, held = merged_clock(bag.name, [*joints.values(), imu, *feet], cfg, period)
    table: dict[str, np.ndarray] = {"t": t}
    names = list(joints)
    for name, values in zip(names, held, strict=False):
        table[f"meas_q_{name}"] = values[:, 0]
    if rates:
        for name, values in zip(names, held, strict=False):
            table[f"meas_v_{name}"] = values[:, 1]
    table |= dict(zip(imu_columns(cfg.imu.link), held[len(names)].T, strict=True))
    for sensor, values in zip(cfg.feet.wrenches, held[len(names) + 1:], strict=True):
        table |= dict(zip(wrench_columns(sensor.frame), values.T, strict=True))
    return pd.DataFrame(table)


__all__ = ["joints_by_name", "whole_bag_table"]
