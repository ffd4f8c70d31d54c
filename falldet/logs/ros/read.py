"""ROS 2 bags in (docs/logs.md, "ROS 2 bags"): a robot's rosbag2 bags, read through a topic map, as a log.

:func:`read_bags` reads rosbag2 bags (a bag directory, sqlite3 or MCAP storage, a bare ``.mcap`` / ``.db3`` file:
one trajectory per bag, :mod:`falldet.logs.ros.discover`) through a topic map
(:class:`~falldet.logs.ros.topic_map.RosMapConfig`, ``ros=NAME``) into a :class:`~falldet.logs.tables.LogSet` with the
measured columns of :data:`~falldet.schema.LOG_MEASURED_COLUMNS`, which ``+experiment=detect`` then checks and
resamples as any log: each topic's messages decoded (:mod:`falldet.logs.ros.decode`), checked, merged on one clock
and turned into the planar signals (:mod:`falldet.logs.ros.frames`).

Time: every message's header stamp (integer ns) is its time. Each topic's stamps must strictly increase.
The signals are merged on one clock, the union of their stamps, each held at its last message at or before
each instant (a zero-order hold: nothing from the future); the log runs from the first instant every signal
has a value to the last instant every signal still publishes, so no value is held past its topic's end. The
merged log is then put on the model's instants by :mod:`falldet.logs.resample`'s causal hold; the two holds
compose into one: at ``k T`` each signal's last message at or before ``k T``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from falldet.checks import check_all
from falldet.errors import DatasetError
from falldet.logs.plausibility import FOOT_WARN, STANDING_FORCE
from falldet.logs.ros.decode import NS, Stream, imu_stream, joint_streams, wrench_stream
from falldet.logs.ros.discover import trajectory_ids
from falldet.logs.ros.frames import quaternion_to_pitch, sagittal_wrench, two_point_forces, unit_axis
from falldet.logs.ros.rosbags_lib import rosbag2_module
from falldet.logs.ros.topic_map import (
    IMU_TYPE,
    JOINT_STATE_TYPE,
    WRENCH_TYPE,
    FootSensors,
    ForceSensorMap,
    RosMapConfig,
    TimeOrigin,
)
from falldet.logs.tables import LOG_SUFFIXES, OUTCOMES_STEM, LogSet, read_outcomes
from falldet.schema import JOINT_NAMES, LOG_OPTIONAL_MEASURED_COLUMNS, MIN_LOG_RATE_HZ

log = logging.getLogger(__name__)

#: The longest interval between two messages of a topic, in model periods (as a log's, logs.MAX_GAP_PERIODS).
MAX_GAP_PERIODS = 2.0


def map_topics(cfg: RosMapConfig) -> dict[str, tuple[str, str]]:
    """Topic -> (message type, the map key naming it)."""
    joint_key = "ros.joint_topics" if cfg.joint_topics else "ros.joint_states"
    topics = {topic: (JOINT_STATE_TYPE, joint_key) for topic in cfg.joint_state_topics()}
    topics[cfg.imu.topic] = (IMU_TYPE, "ros.imu.topic")
    f = cfg.feet
    groups = {"heel": f.heel, "toe": f.toe} if f.kind == FootSensors.points else {"wrenches": f.wrenches}
    for key, sensors in groups.items():
        for i, sensor in enumerate(sensors):
            topics[sensor.topic] = (WRENCH_TYPE, f"ros.feet.{key}[{i}].topic")
    return topics


def read_raw(bag: Path, cfg: RosMapConfig) -> dict[str, list[bytes]]:
    """The raw CDR messages of each of the map's topics, in the bag's order; DatasetError for a missing topic
    (listing the bag's), a topic of another message type, a topic without messages or an unreadable bag."""
    rosbag2 = rosbag2_module()
    wanted = map_topics(cfg)
    try:
        with rosbag2.Reader(bag) as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
            for topic, (msgtype, key) in wanted.items():
                if topic in types and types[topic] != msgtype:
                    raise DatasetError(f"bag {bag.name}: topic {topic} carries {types[topic]}, a message type the "
                                       f"map cannot read there ({key} must be a {msgtype} topic)")
            for topic, (_, key) in wanted.items():
                if topic not in types:
                    raise DatasetError(f"bag {bag.name}: no topic {topic} ({key}, ros={cfg.name}); the bag has "
                                       f"topics {sorted(types)}")
            raws: dict[str, list[bytes]] = {topic: [] for topic in wanted}
            for connection, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic in wanted]):
                raws[connection.topic].append(raw)
    except DatasetError:
        raise
    except Exception as exc:  # rosbags raises its own ReaderError, sqlite3 / MCAP errors on a corrupt bag
        raise DatasetError(f"cannot read the bag {bag}: {type(exc).__name__}: {exc}") from None
    for topic, messages in raws.items():
        if not messages:
            raise DatasetError(f"bag {bag.name}: topic {topic} has no message")
    return raws


def check_stream(bag: str, stream: Stream, period: float) -> None:
    """Strictly increasing stamps, a rate of at least MIN_LOG_RATE_HZ and no hole longer than MAX_GAP_PERIODS
    model periods (one line naming bag, topic and message)."""
    stamps = stream.stamps
    dt = np.diff(stamps)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0]) + 1
        what = "repeat the one before" if dt[i - 1] == 0 else "go backwards"
        raise DatasetError(f"bag {bag}, {stream.label}, message {i}: header stamps {what} ({int(stamps[i])} ns "
                           f"after {int(stamps[i - 1])} ns); a topic's stamps must strictly increase")
    if stamps.size < 2:
        raise DatasetError(f"bag {bag}, {stream.label}: one message; a signal needs a rate, so two at least")
    median = float(np.median(dt)) / NS
    if 1.0 / median < MIN_LOG_RATE_HZ:
        raise DatasetError(f"bag {bag}, {stream.label}: published at {1.0 / median:.4g} Hz (median interval "
                           f"{median:.4g} s), below the {MIN_LOG_RATE_HZ:g} Hz a log needs")
    gap = float(dt.max()) / NS
    if gap > MAX_GAP_PERIODS * period + 1e-9:
        i = int(np.argmax(dt)) + 1
        raise DatasetError(f"bag {bag}, {stream.label}, message {i}: a hole of {gap:.4g} s between messages, longer "
                           f"than {MAX_GAP_PERIODS:g} model periods ({MAX_GAP_PERIODS * period:.4g} s)")


def merge(streams: Sequence[Stream]) -> tuple[np.ndarray, list[np.ndarray]]:
    """``(instants (ns), each stream's values held at them)``: the union of the stamps from the first at which
    every stream has a message to the last at which none has ended, each stream at its last message at or
    before each instant."""
    start = max(int(s.stamps[0]) for s in streams)
    stop = min(int(s.stamps[-1]) for s in streams)
    union = np.unique(np.concatenate([s.stamps for s in streams]))
    instants = union[(union >= start) & (union <= stop)]
    return instants, [s.values[np.searchsorted(s.stamps, instants, side="right") - 1] for s in streams]


def merged_clock(bag: str, streams: Sequence[Stream], cfg: RosMapConfig, period: float
                 ) -> tuple[np.ndarray, list[np.ndarray]]:
    """``(t (s), each stream held at t)``: the streams checked (:func:`check_stream`) and merged on one clock
    (:func:`merge`), ``t`` from the map's time origin; a DatasetError when they never all have a value at once."""
    for stream in streams:
        check_stream(bag, stream, period)
    instants, held = merge(streams)
    if instants.size == 0:
        spans = ", ".join(f"{s.label} {s.stamps[0] / NS:.6g}-{s.stamps[-1] / NS:.6g} s" for s in streams)
        raise DatasetError(f"bag {bag}: its signals never all have a value at once ({spans})")
    origin = 0 if cfg.time_origin == TimeOrigin.zero else min(int(s.stamps[0]) for s in streams)
    return (instants - origin) / NS, held


def _force_columns(cfg: RosMapConfig, held: dict[str, np.ndarray], heel_x: float, toe_x: float) -> np.ndarray:
    """``(heel x, heel z, toe x, toe z)`` in the foot frame, all feet summed."""
    f = cfg.feet
    if f.kind == FootSensors.points:
        def total(sensors: list[ForceSensorMap]) -> np.ndarray:
            """``(F_x, F_z)`` of a point's sensors, summed (one per foot)."""
            return sum(sagittal_wrench(held[s.topic], s)[:, :2] for s in sensors)  # type: ignore[return-value]

        return np.column_stack([total(f.heel), total(f.toe)])
    return sum(two_point_forces(sagittal_wrench(held[s.topic], s), s.position, heel_x, toe_x)  # type: ignore
               for s in f.wrenches)


def bag_table(bag: Path, cfg: RosMapConfig, *, period: float, foot_points: tuple[float, float]) -> pd.DataFrame:
    """One bag as a log table: ``t`` (s) and the measured columns (joint rates when every JointState carries
    them), one row per merged instant."""
    raws = read_raw(bag, cfg)
    joint_maps = cfg.joint_maps()
    wanted = list(dict.fromkeys(n for m in joint_maps.values() for n in m.names))
    try:  # the decoders name topic and message; the bag is named here
        joints, with_rates = joint_streams(raws[cfg.joint_states], cfg.joint_states, wanted)
        imu = imu_stream(raws[cfg.imu.topic], cfg.imu.topic)
        forces = {s.topic: wrench_stream(raws[s.topic], s.topic) for s in cfg.force_sensors()}
    except DatasetError as exc:
        raise DatasetError(f"bag {bag.name}, {exc}") from None
    with_rates = with_rates and cfg.velocities
    t, held_list = merged_clock(bag.name, [*joints.values(), imu, *forces.values()], cfg, period)
    held = dict(zip([*joints, "__imu__", *forces], held_list, strict=True))
    table: dict[str, np.ndarray] = {"t": t}
    for joint, jmap in joint_maps.items():
        values = np.mean([held[n] for n in jmap.names], axis=0)
        table[f"meas_{joint}"] = jmap.sign * (values[:, 0] - jmap.offset)
        if with_rates:
            table[f"meas_v_{joint}"] = jmap.sign * values[:, 1]
    q = held["__imu__"]
    table["meas_imu_pitch"] = quaternion_to_pitch(q[:, :4], cfg.imu.axis, cfg.imu.up) - cfg.imu.offset
    table["meas_imu_rate"] = q[:, 4:7] @ unit_axis(cfg.imu.axis)
    points = _force_columns(cfg, held, *foot_points)
    for j, column in enumerate(("meas_f_heel_x", "meas_f_heel_z", "meas_f_toe_x", "meas_f_toe_z")):
        table[column] = points[:, j]
    frame = pd.DataFrame(table)
    order = ["t", *(f"meas_{j}" for j in JOINT_NAMES),
             *(c for c in LOG_OPTIONAL_MEASURED_COLUMNS if c in frame.columns),
             "meas_imu_pitch", "meas_imu_rate", "meas_f_heel_x", "meas_f_heel_z", "meas_f_toe_x", "meas_f_toe_z"]
    frame = frame[order]
    _check_standing(bag.name, frame, cfg)
    return frame


def _check_standing(bag: str, frame: pd.DataFrame, cfg: RosMapConfig) -> None:
    """The IMU's sign and offset against a standing first sample (heel and toe loaded: the foot flat, so the
    torso pitch is ankle + knee + hip): a warning when they disagree by more than the log tables'
    FOOT_WARN (:mod:`falldet.logs.plausibility`: one standing rule for tables and bags), naming the map's settings."""
    if frame.empty:
        return
    first = frame.iloc[0]
    if not (first["meas_f_heel_z"] > STANDING_FORCE and first["meas_f_toe_z"] > STANDING_FORCE):
        return
    foot = first["meas_imu_pitch"] - sum(first[f"meas_{j}"] for j in JOINT_NAMES)
    if abs(foot) > FOOT_WARN:
        log.warning("bag %s: at its first sample heel and toe carry %.0f N and %.0f N (standing), yet the IMU pitch "
                    "and the joints put the foot at %.3g rad, not flat: check ros.imu.axis / up / offset and the "
                    "joints' sign and offset (ros=%s)", bag, first["meas_f_heel_z"], first["meas_f_toe_z"], foot,
                    cfg.name)


def check_window(bag: str, table: pd.DataFrame, period: float, n_window: int, t_start: float) -> None:
    """A DatasetError when the bag gives fewer than one window of the model's instants from ``t_start``."""
    t = table["t"].to_numpy(dtype=float)
    if t.size:
        first = int(np.ceil((max(t[0], t_start) - 1e-9) / period))
        count = max(0, int(np.floor((t[-1] + 1e-9) / period)) - first + 1)
        span = f"every signal has a value from t = {t[0]:.4g} s to {t[-1]:.4g} s"
    else:
        count, span = 0, "its signals never all have a value at once"
    if count < n_window:
        raise DatasetError(f"bag {bag} is shorter than one window: {span}, {count} samples at the model's period "
                           f"{period:g} s from t = {t_start:g} s (eval.t_transient), fewer than n_window={n_window} "
                           f"({n_window * period:.3g} s)")


def read_bags(bags: Sequence[Path], cfg: RosMapConfig, *, foot_points: tuple[float, float], period: float,
              n_window: int, t_start: float, outcomes: str | Path | None = None) -> LogSet:
    """The bags as a :class:`LogSet` (one trajectory per bag, ids by :func:`trajectory_ids`), with the outcomes
    table (``outcomes``, else the bags' folder's ``outcomes.parquet`` / ``.csv``) and the map's robot.

    ``foot_points``: the heel and toe x of the model's foot frame (for ``kind: wrench``); ``period``,
    ``n_window``, ``t_start``: the model's, for the rate and length checks. A map read through a whole robot's
    URDF (``ros.whole``) gives a whole robot's log (:mod:`falldet.logs.whole_logs`), which detect then reads
    through the robot's kinematics for a whole or a planar model.
    """
    check_all(cfg)
    if outcomes is None and len(bags) > 0:
        folder = bags[0].parent
        found = [folder / f"{OUTCOMES_STEM}{s}" for s in LOG_SUFFIXES if (folder / f"{OUTCOMES_STEM}{s}").is_file()]
        if len(found) > 1:
            raise DatasetError(f"detect.logs={folder}: two outcomes tables {[p.name for p in found]}; keep one")
        outcomes = found[0] if found else None
    from falldet.logs.ros.read_whole import whole_bag_table  # it reads this module's merge

    frames = []
    for tid, bag in zip(trajectory_ids(bags, outcomes=outcomes), bags, strict=True):
        if cfg.kinematic:  # a whole robot's log, read through its URDF when the model's instants are known
            table = whole_bag_table(bag, cfg, period=period)
        else:
            table = bag_table(bag, cfg, period=period, foot_points=foot_points)
        check_window(bag.name, table, period, n_window, t_start)
        table.insert(0, "trajectory_id", np.int64(tid))
        frames.append(table.assign(_file=bag.name, _row=np.arange(len(table))))
    samples = pd.concat(frames, ignore_index=True)
    return LogSet(samples, tuple(bags), read_outcomes(outcomes) if outcomes is not None else None, cfg.robot or None,
                  stamps=str(cfg.stamps))


__all__ = [
    "MAX_GAP_PERIODS",
    "bag_table",
    "check_stream",
    "check_window",
    "map_topics",
    "merge",
    "merged_clock",
    "read_bags",
    "read_raw",
]
