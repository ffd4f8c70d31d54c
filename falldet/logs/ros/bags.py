"""ROS 2 bags in and out (docs/logs.md, "ROS 2 bags"): a robot's rosbag2 as a log, and a log as a bag.

:func:`read_bags` reads rosbag2 bags (a bag directory, sqlite3 or MCAP storage, a bare ``.mcap`` /
``.db3`` file, or a folder of them: one trajectory per bag) through a topic map
(:class:`~falldet.logs.ros.topic_map.RosMapConfig`, ``ros=NAME``) into a :class:`~falldet.logs.tables.LogSet` with the
measured columns of :data:`~falldet.schema.LOG_MEASURED_COLUMNS`, which ``+experiment=detect`` then checks and
resamples as any log. :func:`write_bag` writes one trajectory of a log as a bag with a map's topics
(``+experiment=export``). Built on ``rosbags`` (the ``falldet[ros]`` extra, imported only here and only when
a bag is read or written): its typestore's ROS 2 message classes, no ROS installation.

Time: every message's header stamp (integer ns) is its time. Each topic's stamps must strictly increase.
The signals are merged on one clock, the union of their stamps, each held at its last message at or before
each instant (a zero-order hold: nothing from the future); the log runs from the first instant every signal
has a value to the last instant every signal still publishes, so no value is held past its topic's end. The
merged log is then put on the model's instants by :mod:`falldet.logs.resample`'s causal hold; the two holds
compose into one: at ``k T`` each signal's last message at or before ``k T``.

Decoding: a topic whose messages all have one CDR layout (the same length, frame and joint names, as a
driver publishes them) is decoded at once with numpy at the offsets of its first message, checked against
the typestore's own decoding of its first and last messages; any other topic message by message through the
typestore.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from falldet.errors import ConfigError, DatasetError
from falldet.logs.ros.topic_map import (
    IMU_TYPE,
    JOINT_STATE_TYPE,
    WRENCH_TYPE,
    FootSensors,
    ForceSensorMap,
    RosMapConfig,
    TimeOrigin,
    axis_vector,
    validate_ros_map,
)
from falldet.logs.tables import LOG_SUFFIXES, OUTCOMES_STEM, LogSet, read_outcomes
from falldet.schema import JOINT_NAMES, LOG_OPTIONAL_MEASURED_COLUMNS, MIN_LOG_RATE_HZ

log = logging.getLogger(__name__)

#: Files that are a bag by themselves (rosbag2 storage files without their metadata.yaml).
BAG_FILE_SUFFIXES: tuple[str, ...] = (".mcap", ".db3")
#: The storages a bag may be written in (``export.storage``).
STORAGES: tuple[str, ...] = ("sqlite3", "mcap")
#: The longest interval between two messages of a topic, in model periods (as a log's, logs.MAX_GAP_PERIODS).
MAX_GAP_PERIODS = 2.0
#: A standing sample: both heel and toe carry more than this (N); its foot should then be flat.
STANDING_FORCE = 15.0
#: Largest foot angle (rad) the IMU and joints may imply at a standing first sample before a warning.
STANDING_FOOT_ANGLE = 0.1
_CDR_LE = b"\x00\x01"
_NS = 1_000_000_000


# ----------------------------------------------------------------------------- which paths are bags
def is_bag(path: Path) -> bool:
    """A rosbag2 directory (with metadata.yaml) or a bare ``.mcap`` / ``.db3`` storage file."""
    return (path.is_dir() and (path / "metadata.yaml").is_file()) or (path.is_file()
                                                                     and path.suffix in BAG_FILE_SUFFIXES)


def bag_paths(path: str | Path) -> list[Path] | None:
    """The bags of ``detect.logs``: the path itself, or a folder's bags (sorted); None when it holds none (tables).

    A folder with both bags and log tables is a DatasetError (one kind of log per run).
    """
    path = Path(path)
    if is_bag(path):
        return [path]
    if not path.is_dir():
        return None
    bags = sorted(p for p in path.iterdir() if is_bag(p))
    if not bags:
        return None
    tables = [p.name for p in path.iterdir() if p.is_file() and p.suffix in LOG_SUFFIXES and p.stem != OUTCOMES_STEM]
    if tables:
        raise DatasetError(f"detect.logs={path}: the folder holds both ROS 2 bags ({bags[0].name}, ...) and log tables "
                           f"({tables[0]}, ...); keep one kind")
    return bags


def trajectory_ids(bags: Sequence[Path]) -> list[int]:
    """Each bag's trajectory id: the number its name ends with (``trajectory_00012`` -> 12) when every bag has a
    distinct one, else the bags' rank in name order (0, 1, ...)."""
    found = [re.search(r"(\d+)$", p.stem if p.is_file() else p.name) for p in bags]
    ids = [int(m.group(1)) if m else None for m in found]
    if None not in ids and len(set(ids)) == len(ids):
        return [int(i) for i in ids]  # type: ignore[arg-type]
    return list(range(len(bags)))


# ----------------------------------------------------------------------------- rosbags, lazily
def _rosbags() -> Any:
    try:
        import rosbags.rosbag2 as rosbag2
    except ImportError:
        raise ConfigError("reading or writing ROS 2 bags needs the rosbags package: pip install 'falldet[ros]'"
                          ) from None
    return rosbag2


@cache
def typestore() -> Any:
    """rosbags' ROS 2 typestore (Humble: JointState, Imu and WrenchStamped are the same in every ROS 2 release)."""
    _rosbags()
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


# ----------------------------------------------------------------------------- conversions (numpy only)
def _axis(name: str) -> np.ndarray:
    return np.asarray(axis_vector(name, "axis"))


def imu_frame(axis: str, up: str) -> np.ndarray:
    """Rows: the IMU frame's forward, left (pitch axis) and up unit vectors, in IMU coordinates (forward = left x
    up)."""
    a, u = _axis(axis), _axis(up)
    return np.vstack([np.cross(a, u), a, u])


def quaternion_to_pitch(quaternions: np.ndarray, axis: str, up: str) -> np.ndarray:
    """Pitch (rad) of each orientation ``(x, y, z, w)`` of an IMU frame in its world frame (z up), about the frame's
    ``axis`` (the robot's left) with ``up`` its upright axis.

    With ``f`` the forward axis (left x up) in the world, the pitch is ``atan2(-f_z, s |f_xy|)``, ``s`` the sign of
    the up axis's world z: the yaw-pitch-roll (ZYX) pitch for a torso within 90 degrees of upright, continued
    past it (a torso upside down); independent of the yaw, exact for any roll within 90 degrees.
    """
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_quat(quaternions).as_matrix()  # (n, 3, 3): IMU -> world
    frame = imu_frame(axis, up)
    f = rot @ frame[0]
    u_z = rot[:, 2, :] @ frame[2]
    s = np.where(u_z < 0, -1.0, 1.0)
    return np.arctan2(-f[:, 2], s * np.hypot(f[:, 0], f[:, 1]))


def pitch_to_quaternion(pitch: np.ndarray, axis: str, up: str) -> np.ndarray:
    """The orientations ``(x, y, z, w)`` of an IMU frame pitched by ``pitch`` about the world's y (no roll, no yaw):
    the inverse of :func:`quaternion_to_pitch`. ``R = R_y(pitch) [f; a; u]``."""
    from scipy.spatial.transform import Rotation

    pitch = np.asarray(pitch, dtype=float)
    c, s = np.cos(pitch), np.sin(pitch)
    ry = np.zeros((pitch.size, 3, 3))
    ry[:, 0, 0], ry[:, 0, 2], ry[:, 1, 1], ry[:, 2, 0], ry[:, 2, 2] = c, s, 1.0, -s, c
    return Rotation.from_matrix(ry @ imu_frame(axis, up)).as_quat()


def sensor_axes(sensor: ForceSensorMap) -> np.ndarray:
    """Rows: the foot's forward (along the sole), normal (up) and pitch (y = up x forward) axes in the sensor's
    coordinates."""
    f, u = _axis(sensor.forward), _axis(sensor.up)
    return np.vstack([f, u, np.cross(u, f)])


def sagittal_wrench(wrench: np.ndarray, sensor: ForceSensorMap) -> np.ndarray:
    """``(F_x, F_z, M_y)`` in the foot frame of each sensor reading ``(fx, fy, fz, tx, ty, tz)``: the ground's
    wrench on the foot about the sensor's origin (``sign`` flips a sensor reporting the opposite)."""
    axes = sensor_axes(sensor)
    return sensor.sign * np.column_stack([wrench[:, :3] @ axes[0], wrench[:, :3] @ axes[1], wrench[:, 3:] @ axes[2]])


def two_point_forces(sagittal: np.ndarray, position: Sequence[float], heel_x: float, toe_x: float) -> np.ndarray:
    """Heel and toe forces ``(heel x, heel z, toe x, toe z)`` in the foot frame of a foot wrench ``(F_x, F_z, M_y)``
    about the point ``position = (x_s, z_s)``, the two points on the sole (z = 0) at ``heel_x < toe_x``.

    The centre of pressure is ``x_cop = x_s - (M_y + z_s F_x) / F_z`` (the moment about the sole's point under
    the sensor: the wrench's own plus the lever of its tangential force); the normal force is split by the lever
    rule, ``toe_z = F_z (x_cop - heel_x) / (toe_x - heel_x)``, ``heel_z = F_z - toe_z``, written without the
    division by ``F_z``; the tangential force is split like the normal load (the share clipped to [0, 1],
    halves without load), as falldet's contact splits friction on a flat foot.
    """
    fx, fz, my = sagittal.T
    xs, zs = float(position[0]), float(position[1])
    toe_z = (fz * (xs - heel_x) - my - zs * fx) / (toe_x - heel_x)
    heel_z = fz - toe_z
    share = np.full_like(fz, 0.5)
    np.divide(heel_z, fz, out=share, where=fz > 0)
    heel_share = np.clip(share, 0.0, 1.0)
    return np.column_stack([heel_share * fx, heel_z, (1.0 - heel_share) * fx, toe_z])


def wrench_of_points(points: np.ndarray, position: Sequence[float], heel_x: float, toe_x: float) -> np.ndarray:
    """``(F_x, F_z, M_y)`` about ``position`` of heel and toe forces ``(heel x, heel z, toe x, toe z)`` on the sole:
    the inverse of :func:`two_point_forces` (up to the tangential split). ``M_y = sum (z_i - z_s) f_ix -
    (x_i - x_s) f_iz``, z_i = 0."""
    hx, hz, tx, tz = points.T
    xs, zs = float(position[0]), float(position[1])
    my = -zs * (hx + tx) - (heel_x - xs) * hz - (toe_x - xs) * tz
    return np.column_stack([hx + tx, hz + tz, my])


# ----------------------------------------------------------------------------- decoding the messages
@dataclass
class Stream:
    """One topic's (or one joint's) messages: header stamps (ns, int64) and values (n, k)."""

    label: str  # what the errors call it: "topic /imu" or "joint leg_left_4_joint of topic /joint_states"
    stamps: np.ndarray
    values: np.ndarray


def _u32(raw: bytes | memoryview, offset: int) -> int:
    return int.from_bytes(raw[offset:offset + 4], "little")


def _pad(r: int, size: int) -> int:
    return r + (-r) % size


def _header_end(raw: bytes) -> int:
    """Offset (from the CDR data start, after the 4-byte encapsulation) just after std_msgs/Header."""
    return 12 + _u32(raw, 4 + 8)


def _sequence(raw: bytes, r: int) -> tuple[int, int, int]:
    """A float64 sequence at ``r``: (count offset, data offset, next r)."""
    r = _pad(r, 4)
    n = _u32(raw, 4 + r)
    count_at, r = r, r + 4
    if n:
        r = _pad(r, 8)
    return count_at, r, r + 8 * n


def _stack(raws: list[bytes]) -> np.ndarray | None:
    """The messages as one (n, L) byte array when they are all little-endian CDR of one length, else None."""
    length = len(raws[0])
    if any(len(r) != length for r in raws) or any(bytes(r[:2]) != _CDR_LE for r in raws):
        return None
    return np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(len(raws), length)


def _same(arr: np.ndarray, start: int, stop: int) -> bool:
    return bool((arr[:, start:stop] == arr[0, start:stop]).all())


def _floats(arr: np.ndarray, offset: int, count: int) -> np.ndarray:
    """``count`` little-endian float64 of every row from byte ``offset`` (absolute)."""
    return np.ascontiguousarray(arr[:, offset:offset + 8 * count]).view("<f8").reshape(len(arr), count)


def _stamps(arr: np.ndarray) -> np.ndarray:
    sec = np.ascontiguousarray(arr[:, 4:8]).view("<i4").ravel().astype(np.int64)
    nsec = np.ascontiguousarray(arr[:, 8:12]).view("<u4").ravel().astype(np.int64)
    return sec * _NS + nsec


def _stamp_of(msg: Any) -> int:
    return int(msg.header.stamp.sec) * _NS + int(msg.header.stamp.nanosec)


def decode_joint_states(raws: list[bytes]) -> tuple[np.ndarray, list[str], np.ndarray, np.ndarray | None] | None:
    """Fast path: ``(stamps, names, positions (n, J), velocities (n, J) or None)`` of JointState messages sharing
    one layout and one name list; None when they do not."""
    arr = _stack(raws)
    if arr is None:
        return None
    raw = bytes(raws[0])
    r = _pad(_header_end(raw), 4)
    count = _u32(raw, 4 + r)
    r += 4
    for _ in range(count):
        r = _pad(r, 4)
        r += 4 + _u32(raw, 4 + r)
    names_end = r
    seqs = []
    for _ in range(3):  # position, velocity, effort
        count_at, data_at, r = _sequence(raw, r)
        seqs.append((count_at, data_at, _u32(raw, 4 + count_at)))
    if not _same(arr, 12, 4 + names_end) or not all(_same(arr, 4 + c, 8 + c) for c, _, _ in seqs):
        return None
    (_, pos_at, n_pos), (_, vel_at, n_vel) = seqs[0], seqs[1]
    if n_pos != count or n_vel not in (0, count):
        return None
    positions = _floats(arr, 4 + pos_at, count)
    velocities = _floats(arr, 4 + vel_at, count) if n_vel else None
    ts = typestore()
    names = []
    for i in (0, len(raws) - 1):  # the typestore's decoding agrees with the offsets
        msg = ts.deserialize_cdr(raws[i], JOINT_STATE_TYPE)
        names = list(msg.name)
        if not np.array_equal(msg.position, positions[i], equal_nan=True) or (
                velocities is not None and not np.array_equal(msg.velocity, velocities[i], equal_nan=True)):
            return None
    return _stamps(arr), names, positions, velocities


def joint_streams(raws: list[bytes], topic: str, wanted: Sequence[str]) -> tuple[dict[str, Stream], bool]:
    """Per wanted joint name, its stream ``(position, velocity)`` (velocity NaN where absent), and whether every
    message carried velocities. DatasetError for a name no message carries (naming those present)."""
    fast = decode_joint_states(raws)
    if fast is not None:
        stamps, names, positions, velocities = fast
        missing = [n for n in wanted if n not in names]
        if missing:
            raise DatasetError(f"topic {topic}: no joint {missing} in its JointState messages (ros.<joint>.names); "
                               f"they name {names}")
        out = {}
        for name in wanted:
            j = names.index(name)
            vel = velocities[:, j] if velocities is not None else np.full(len(stamps), np.nan)
            out[name] = Stream(f"joint {name} of topic {topic}", stamps, np.column_stack([positions[:, j], vel]))
        return out, velocities is not None
    ts = typestore()
    rows: dict[str, list[tuple[int, float, float]]] = {n: [] for n in wanted}
    seen: set[str] = set()
    with_rates = True
    for raw in raws:
        msg = ts.deserialize_cdr(raw, JOINT_STATE_TYPE)
        names = list(msg.name)
        seen.update(names)
        has_v = len(msg.velocity) == len(names)
        with_rates &= has_v
        stamp = _stamp_of(msg)
        for name in wanted:
            if name in names:
                j = names.index(name)
                rows[name].append((stamp, float(msg.position[j]), float(msg.velocity[j]) if has_v else np.nan))
    missing = [n for n in wanted if not rows[n]]
    if missing:
        raise DatasetError(f"topic {topic}: no joint {missing} in its JointState messages (ros.<joint>.names); "
                           f"they name {sorted(seen)}")
    out = {}
    for name in wanted:
        data = np.asarray(rows[name], dtype=float)
        out[name] = Stream(f"joint {name} of topic {topic}", np.asarray([r[0] for r in rows[name]], dtype=np.int64),
                           data[:, 1:])
    return out, with_rates


def _fixed_layout(raws: list[bytes], msgtype: str, fields: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Fast path of Imu / WrenchStamped: (stamps, the ``fields`` float64 after the header (aligned)), or None."""
    arr = _stack(raws)
    if arr is None or not _same(arr, 12, 16):
        return None
    start = 4 + _pad(_header_end(bytes(raws[0])), 8)
    return _stamps(arr), _floats(arr, start, fields)


def imu_stream(raws: list[bytes], topic: str) -> Stream:
    """``(qx, qy, qz, qw, wx, wy, wz)`` of each Imu message."""
    fast = _fixed_layout(raws, IMU_TYPE, 4 + 9 + 3)  # orientation, its covariance, angular velocity
    ts = typestore()
    stream = None
    if fast is not None:
        stamps, floats = fast
        values = np.column_stack([floats[:, :4], floats[:, 13:16], floats[:, 4]])
        msg = ts.deserialize_cdr(raws[-1], IMU_TYPE)
        o, w = msg.orientation, msg.angular_velocity
        if np.array_equal(values[-1], [o.x, o.y, o.z, o.w, w.x, w.y, w.z, msg.orientation_covariance[0]]) and \
                stamps[-1] == _stamp_of(msg):
            stream = Stream(f"topic {topic}", stamps, values)
    if stream is None:
        msgs = [ts.deserialize_cdr(raw, IMU_TYPE) for raw in raws]
        values = np.array([[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w, m.angular_velocity.x,
                            m.angular_velocity.y, m.angular_velocity.z, m.orientation_covariance[0]] for m in msgs],
                          dtype=float)
        stream = Stream(f"topic {topic}", np.array([_stamp_of(m) for m in msgs], dtype=np.int64), values)
    unknown = stream.values[:, 7] == -1.0  # REP 145: orientation_covariance[0] = -1, no orientation estimate
    norm = np.linalg.norm(stream.values[:, :4], axis=1)
    bad = unknown | ~(np.abs(norm - 1.0) < 1e-3)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        why = ("has no orientation (orientation_covariance[0] = -1): the torso pitch needs an IMU with an orientation "
               "filter" if unknown[i] else f"has an orientation quaternion of norm {norm[i]:.6g}, not a unit one")
        raise DatasetError(f"topic {topic}, message {i}: {why}")
    return Stream(stream.label, stream.stamps, stream.values[:, :7])


def wrench_stream(raws: list[bytes], topic: str) -> Stream:
    """``(fx, fy, fz, tx, ty, tz)`` of each WrenchStamped message."""
    fast = _fixed_layout(raws, WRENCH_TYPE, 6)
    ts = typestore()
    if fast is not None:
        stamps, values = fast
        msg = ts.deserialize_cdr(raws[-1], WRENCH_TYPE)
        f, t = msg.wrench.force, msg.wrench.torque
        if np.array_equal(values[-1], [f.x, f.y, f.z, t.x, t.y, t.z]) and stamps[-1] == _stamp_of(msg):
            return Stream(f"topic {topic}", stamps, values)
    msgs = [ts.deserialize_cdr(raw, WRENCH_TYPE) for raw in raws]
    values = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z, m.wrench.torque.x, m.wrench.torque.y,
                        m.wrench.torque.z] for m in msgs], dtype=float)
    return Stream(f"topic {topic}", np.array([_stamp_of(m) for m in msgs], dtype=np.int64), values)


# ----------------------------------------------------------------------------- one bag
def map_topics(cfg: RosMapConfig) -> dict[str, tuple[str, str]]:
    """Topic -> (message type, the map key naming it)."""
    topics = {cfg.joint_states: (JOINT_STATE_TYPE, "ros.joint_states"), cfg.imu.topic: (IMU_TYPE, "ros.imu.topic")}
    f = cfg.feet
    groups = {"heel": f.heel, "toe": f.toe} if f.kind == FootSensors.points else {"wrenches": f.wrenches}
    for key, sensors in groups.items():
        for i, sensor in enumerate(sensors):
            topics[sensor.topic] = (WRENCH_TYPE, f"ros.feet.{key}[{i}].topic")
    return topics


def read_raw(bag: Path, cfg: RosMapConfig) -> dict[str, list[bytes]]:
    """The raw CDR messages of each of the map's topics, in the bag's order; DatasetError for a missing topic
    (listing the bag's), a topic of another message type, a topic without messages or an unreadable bag."""
    rosbag2 = _rosbags()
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
        raise DatasetError(f"bag {bag}, {stream.label}, message {i}: header stamps go backwards ({stamps[i]} ns "
                           f"after {stamps[i - 1]} ns)")
    if stamps.size < 2:
        raise DatasetError(f"bag {bag}, {stream.label}: one message; a signal needs a rate, so two at least")
    median = float(np.median(dt)) / _NS
    if 1.0 / median < MIN_LOG_RATE_HZ:
        raise DatasetError(f"bag {bag}, {stream.label}: published at {1.0 / median:.4g} Hz (median interval "
                           f"{median:.4g} s), below the {MIN_LOG_RATE_HZ:g} Hz a log needs")
    gap = float(dt.max()) / _NS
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


def _force_columns(cfg: RosMapConfig, held: dict[str, np.ndarray], heel_x: float, toe_x: float) -> np.ndarray:
    """``(heel x, heel z, toe x, toe z)`` in the foot frame, all feet summed."""
    f = cfg.feet
    if f.kind == FootSensors.points:
        def total(sensors: list[ForceSensorMap]) -> np.ndarray:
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
    joints, with_rates = joint_streams(raws[cfg.joint_states], cfg.joint_states, wanted)
    with_rates = with_rates and cfg.velocities
    imu = imu_stream(raws[cfg.imu.topic], cfg.imu.topic)
    forces = {s.topic: wrench_stream(raws[s.topic], s.topic) for s in cfg.force_sensors()}
    streams = [*joints.values(), imu, *forces.values()]
    for stream in streams:
        check_stream(bag.name, stream, period)
    instants, held_list = merge(streams)
    if instants.size == 0:
        spans = ", ".join(f"{s.label} {s.stamps[0] / _NS:.6g}-{s.stamps[-1] / _NS:.6g} s" for s in streams)
        raise DatasetError(f"bag {bag.name}: its signals never all have a value at once ({spans})")
    held = dict(zip([*joints, "__imu__", *forces], held_list, strict=True))
    origin = 0 if cfg.time_origin == TimeOrigin.zero else min(int(s.stamps[0]) for s in streams)
    table: dict[str, np.ndarray] = {"t": (instants - origin) / _NS}
    for joint, jmap in joint_maps.items():
        values = np.mean([held[n] for n in jmap.names], axis=0)
        table[f"meas_{joint}"] = jmap.sign * (values[:, 0] - jmap.offset)
        if with_rates:
            table[f"meas_v_{joint}"] = jmap.sign * values[:, 1]
    q = held["__imu__"]
    table["meas_imu_pitch"] = quaternion_to_pitch(q[:, :4], cfg.imu.axis, cfg.imu.up) - cfg.imu.offset
    table["meas_imu_rate"] = q[:, 4:] @ _axis(cfg.imu.axis)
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
    torso pitch is ankle + knee + hip): a warning when they disagree by more than STANDING_FOOT_ANGLE."""
    if frame.empty:
        return
    first = frame.iloc[0]
    if not (first["meas_f_heel_z"] > STANDING_FORCE and first["meas_f_toe_z"] > STANDING_FORCE):
        return
    foot = first["meas_imu_pitch"] - sum(first[f"meas_{j}"] for j in JOINT_NAMES)
    if abs(foot) > STANDING_FOOT_ANGLE:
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
    ``n_window``, ``t_start``: the model's, for the rate and length checks.
    """
    validate_ros_map(cfg)
    frames = []
    for tid, bag in zip(trajectory_ids(bags), bags, strict=True):
        table = bag_table(bag, cfg, period=period, foot_points=foot_points)
        check_window(bag.name, table, period, n_window, t_start)
        table.insert(0, "trajectory_id", np.int64(tid))
        frames.append(table.assign(_file=bag.name, _row=np.arange(len(table))))
    if outcomes is None and len(bags) > 0:
        folder = bags[0].parent
        found = [folder / f"{OUTCOMES_STEM}{s}" for s in LOG_SUFFIXES if (folder / f"{OUTCOMES_STEM}{s}").is_file()]
        if len(found) > 1:
            raise DatasetError(f"detect.logs={folder}: two outcomes tables {[p.name for p in found]}; keep one")
        outcomes = found[0] if found else None
    samples = pd.concat(frames, ignore_index=True)
    return LogSet(samples, tuple(bags), read_outcomes(outcomes) if outcomes is not None else None, cfg.robot or None)


# ----------------------------------------------------------------------------- a log as a bag
def write_bag(path: Path, log_table: pd.DataFrame, cfg: RosMapConfig, *, storage: str,
              foot_points: tuple[float, float]) -> Path:
    """One trajectory's measured log (``t`` and the measured columns) as a bag at ``path`` with the map's topics,
    every message stamped (header and bag time) ``t`` in ns: the inverse of :func:`bag_table`.

    Joint angles: each named joint at ``offset + planar / sign`` (both legs alike); the IMU orientation
    pitched about the world's y; force topics: a list's entries share its force equally, and a foot wrench is
    the two points' forces about the sensor (both feet alike), so reading the bag back gives the log's tangential
    forces split like the normal load.
    """
    if storage not in STORAGES:
        raise ConfigError(f"export.storage must be one of {list(STORAGES)}, got {storage!r}")
    validate_ros_map(cfg)
    rosbag2 = _rosbags()
    ts = typestore()
    types = ts.types
    header, stamp_t = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    quat_t, vec_t, wrench_t = (types["geometry_msgs/msg/Quaternion"], types["geometry_msgs/msg/Vector3"],
                               types["geometry_msgs/msg/Wrench"])
    stamps = np.round(log_table["t"].to_numpy(dtype=float) * _NS).astype(np.int64)
    if np.any(np.diff(stamps) <= 0) or stamps.size == 0 or stamps[0] < 0:
        raise DatasetError(f"{path.name}: the log's times must be >= 0 and strictly increasing to make a bag")
    rates = all(c in log_table.columns for c in LOG_OPTIONAL_MEASURED_COLUMNS)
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
    quats = pitch_to_quaternion(log_table["meas_imu_pitch"].to_numpy(dtype=float) + cfg.imu.offset, cfg.imu.axis,
                                cfg.imu.up)
    omega = np.outer(log_table["meas_imu_rate"].to_numpy(dtype=float), _axis(cfg.imu.axis))
    points = log_table[["meas_f_heel_x", "meas_f_heel_z", "meas_f_toe_x", "meas_f_toe_z"]].to_numpy(dtype=float)
    sensor_wrenches: dict[str, np.ndarray] = {}
    feet = cfg.feet
    if feet.kind == FootSensors.points:
        for sensors, cols in ((feet.heel, slice(0, 2)), (feet.toe, slice(2, 4))):
            for s in sensors:
                share = points[:, cols] / len(sensors)
                sensor_wrenches[s.topic] = _to_sensor(np.column_stack([share, np.zeros(len(share))]), s)
    else:
        for s in feet.wrenches:
            sensor_wrenches[s.topic] = _to_sensor(wrench_of_points(points / len(feet.wrenches), s.position,
                                                                   *foot_points), s)
    zeros9 = np.zeros(9)
    plugin = rosbag2.StoragePlugin.MCAP if storage == "mcap" else rosbag2.StoragePlugin.SQLITE3
    with rosbag2.Writer(path, version=9, storage_plugin=plugin) as writer:
        c_js = writer.add_connection(cfg.joint_states, JOINT_STATE_TYPE, typestore=ts)
        c_imu = writer.add_connection(cfg.imu.topic, IMU_TYPE, typestore=ts)
        c_f = {topic: writer.add_connection(topic, WRENCH_TYPE, typestore=ts) for topic in sensor_wrenches}
        js_t, imu_t, ws_t = types[JOINT_STATE_TYPE], types[IMU_TYPE], types[WRENCH_TYPE]
        for k, ns in enumerate(stamps.tolist()):
            head = header(stamp=stamp_t(sec=ns // _NS, nanosec=ns % _NS), frame_id="")
            js = js_t(header=head, name=names, position=positions[k],
                      velocity=velocities[k] if velocities is not None else np.zeros(0), effort=np.zeros(0))
            writer.write(c_js, ns, ts.serialize_cdr(js, JOINT_STATE_TYPE))
            x, y, z, w = quats[k]
            imu = imu_t(header=head, orientation=quat_t(x=x, y=y, z=z, w=w), orientation_covariance=zeros9,
                        angular_velocity=vec_t(x=omega[k, 0], y=omega[k, 1], z=omega[k, 2]),
                        angular_velocity_covariance=zeros9, linear_acceleration=vec_t(x=0.0, y=0.0, z=0.0),
                        linear_acceleration_covariance=zeros9)
            writer.write(c_imu, ns, ts.serialize_cdr(imu, IMU_TYPE))
            for topic, values in sensor_wrenches.items():
                f = values[k]
                msg = ws_t(header=head, wrench=wrench_t(force=vec_t(x=f[0], y=f[1], z=f[2]),
                                                        torque=vec_t(x=f[3], y=f[4], z=f[5])))
                writer.write(c_f[topic], ns, ts.serialize_cdr(msg, WRENCH_TYPE))
    return path


def _to_sensor(sagittal: np.ndarray, sensor: ForceSensorMap) -> np.ndarray:
    """``(fx, fy, fz, tx, ty, tz)`` in the sensor's frame of a foot-frame ``(F_x, F_z, M_y)``: the inverse of
    :func:`sagittal_wrench`."""
    axes = sensor_axes(sensor)
    force = np.outer(sagittal[:, 0], axes[0]) + np.outer(sagittal[:, 1], axes[1])
    return sensor.sign * np.column_stack([force, np.outer(sagittal[:, 2], axes[2])])


__all__ = [
    "BAG_FILE_SUFFIXES",
    "MAX_GAP_PERIODS",
    "STORAGES",
    "Stream",
    "bag_paths",
    "bag_table",
    "check_stream",
    "check_window",
    "imu_frame",
    "is_bag",
    "merge",
    "pitch_to_quaternion",
    "quaternion_to_pitch",
    "read_bags",
    "read_raw",
    "sagittal_wrench",
    "trajectory_ids",
    "two_point_forces",
    "typestore",
    "wrench_of_points",
    "write_bag",
]
