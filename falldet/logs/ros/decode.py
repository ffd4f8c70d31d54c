"""The map's messages decoded (docs/logs.md, "ROS 2 bags"): raw CDR of JointState, Imu and WrenchStamped topics as
:class:`Stream` arrays of header stamps and values.

A topic whose messages all have one CDR layout (the same length, frame and joint names, as a driver publishes
them) is decoded at once with numpy at the offsets of its first message, checked against the typestore's own
decoding of its first and last messages; any other topic message by message through the typestore.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from falldet.errors import DatasetError
from falldet.logs.ros.rosbags_lib import typestore
from falldet.logs.ros.topic_map import IMU_TYPE, JOINT_STATE_TYPE, WRENCH_TYPE

_CDR_LE = b"\x00\x01"
#: Nanoseconds a second: header stamps are integer ns (sec * NS + nanosec).
NS = 1_000_000_000


@dataclass
class Stream:
    """One topic's (or one joint's) messages: header stamps (ns, int64) and values (n, k)."""

    label: str  # what the errors call it: "topic /imu" or "joint leg_left_4_joint of topic /joint_states"
    stamps: np.ndarray
    values: np.ndarray


def _u32(raw: bytes | memoryview, offset: int) -> int:
    """The little-endian uint32 at ``offset`` (CDR's sequence and string lengths)."""
    return int.from_bytes(raw[offset:offset + 4], "little")


def _pad(r: int, size: int) -> int:
    """``r`` rounded up to a multiple of ``size``: CDR aligns each primitive to its own size."""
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
    """Whether every message has the first's bytes ``[start, stop)`` (its layout, so the offsets hold)."""
    return bool((arr[:, start:stop] == arr[0, start:stop]).all())


def _floats(arr: np.ndarray, offset: int, count: int) -> np.ndarray:
    """``count`` little-endian float64 of every row from byte ``offset`` (absolute)."""
    return np.ascontiguousarray(arr[:, offset:offset + 8 * count]).view("<f8").reshape(len(arr), count)


def _stamps(arr: np.ndarray) -> np.ndarray:
    """Each message's header stamp (ns, int64) from its ``sec`` (int32) and ``nanosec`` (uint32)."""
    sec = np.ascontiguousarray(arr[:, 4:8]).view("<i4").ravel().astype(np.int64)
    nsec = np.ascontiguousarray(arr[:, 8:12]).view("<u4").ravel().astype(np.int64)
    return sec * NS + nsec


def _stamp_of(msg: Any) -> int:
    """A decoded message's header stamp (ns)."""
    return int(msg.header.stamp.sec) * NS + int(msg.header.stamp.nanosec)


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


def joint_streams(raws: list[bytes], topic: str, wanted: Sequence[str] | None) -> tuple[dict[str, Stream], bool]:
    """Per wanted joint name (None: every name the messages carry), its stream ``(position, velocity)`` (velocity
    NaN where absent), and whether every message carried velocities. DatasetError for a name no message carries
    (naming those present)."""
    fast = decode_joint_states(raws)
    if fast is not None:
        stamps, names, positions, velocities = fast
        wanted = names if wanted is None else wanted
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
    every = wanted is None
    rows: dict[str, list[tuple[int, float, float]]] = {n: [] for n in wanted or ()}
    seen: set[str] = set()
    with_rates = True
    for i, raw in enumerate(raws):
        msg = ts.deserialize_cdr(raw, JOINT_STATE_TYPE)
        names = list(msg.name)
        if every:
            for name in names:
                rows.setdefault(name, [])
        if len(msg.position) != len(names):
            raise DatasetError(f"topic {topic}, message {i}: a JointState with {len(msg.position)} positions for "
                               f"{len(names)} joint names {names[:6]}; it needs one position per name")
        seen.update(names)
        has_v = len(msg.velocity) == len(names)
        with_rates &= has_v
        stamp = _stamp_of(msg)
        for name in rows:
            if name in names:
                j = names.index(name)
                rows[name].append((stamp, float(msg.position[j]), float(msg.velocity[j]) if has_v else np.nan))
    missing = [n for n in rows if not rows[n]]
    if missing and not every:
        raise DatasetError(f"topic {topic}: no joint {missing} in its JointState messages (ros.<joint>.names); "
                           f"they name {sorted(seen)}")
    out = {}
    for name in rows:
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
    """``(qx, qy, qz, qw, wx, wy, wz, ax, ay, az)`` of each Imu message: orientation, rate, specific force."""
    fast = _fixed_layout(raws, IMU_TYPE, 4 + 9 + 3 + 9 + 3)  # orientation, rate, acceleration and covariances
    ts = typestore()
    stream = None
    if fast is not None:
        stamps, floats = fast
        values = np.column_stack([floats[:, :4], floats[:, 13:16], floats[:, 25:28], floats[:, 4]])
        msg = ts.deserialize_cdr(raws[-1], IMU_TYPE)
        o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
        if np.array_equal(values[-1], [o.x, o.y, o.z, o.w, w.x, w.y, w.z, a.x, a.y, a.z,
                                       msg.orientation_covariance[0]]) and stamps[-1] == _stamp_of(msg):
            stream = Stream(f"topic {topic}", stamps, values)
    if stream is None:
        msgs = [ts.deserialize_cdr(raw, IMU_TYPE) for raw in raws]
        values = np.array([[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w, m.angular_velocity.x,
                            m.angular_velocity.y, m.angular_velocity.z, m.linear_acceleration.x,
                            m.linear_acceleration.y, m.linear_acceleration.z, m.orientation_covariance[0]]
                           for m in msgs], dtype=float)
        stream = Stream(f"topic {topic}", np.array([_stamp_of(m) for m in msgs], dtype=np.int64), values)
    unknown = stream.values[:, 10] == -1.0  # REP 145: orientation_covariance[0] = -1, no orientation estimate
    norm = np.linalg.norm(stream.values[:, :4], axis=1)
    bad = unknown | ~(np.abs(norm - 1.0) < 1e-3)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        why = ("has no orientation (orientation_covariance[0] = -1): the torso pitch needs an IMU with an orientation "
               "filter" if unknown[i] else f"has an orientation quaternion of norm {norm[i]:.6g}, not a unit one")
        raise DatasetError(f"topic {topic}, message {i}: {why}")
    return Stream(stream.label, stream.stamps, stream.values[:, :10])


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


__all__ = ["NS", "Stream", "decode_joint_states", "imu_stream", "joint_streams", "wrench_stream"]
