"""Frame geometry of the ROS 2 signals (docs/logs.md, "ROS 2 bags"), numpy only: an IMU's orientation as the torso
pitch and back, a force sensor's wrench in the foot frame and back, and a foot wrench as heel and toe forces
(the two-point decomposition along the sole) and back.

Reading a bag (:mod:`falldet.logs.ros.read`) uses one direction, writing one (:mod:`falldet.logs.ros.write`) the
other; the axes are a topic map's (:class:`~falldet.logs.ros.topic_map.RosMapConfig`), checked there.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from falldet.logs.ros.topic_map import ForceSensorMap, axis_vector


def unit_axis(name: str) -> np.ndarray:
    """The unit vector of a map's axis name (``"-z"`` -> (0, 0, -1))."""
    return np.asarray(axis_vector(name, "axis"))


def imu_frame(axis: str, up: str) -> np.ndarray:
    """Rows: the IMU frame's forward, left (pitch axis) and up unit vectors, in IMU coordinates (forward = left x
    up)."""
    a, u = unit_axis(axis), unit_axis(up)
    return np.vstack([np.cross(a, u), a, u])


def quaternion_to_pitch(quaternions: np.ndarray, axis: str, up: str) -> np.ndarray:
    """Pitch (rad) of each orientation ``(x, y, z, w)`` of an IMU frame in its world frame (z up), about the frame's
    ``axis`` (the robot's left) with ``up`` its upright axis.

    With ``f`` the forward axis (left x up) in the world, the pitch is ``atan2(-f_z, s |f_xy|)``, ``s`` the sign of
    the up axis's world z: the yaw-pitch-roll (ZYX) pitch for a torso within 90 degrees of upright, continued
    past it (a torso upside down); independent of the yaw, exact for any roll within 90 degrees.
    """
    from scipy.spatial.transform import Rotation

    return rotation_pitch(Rotation.from_quat(quaternions).as_matrix(), axis, up)


def rotation_pitch(rotations: np.ndarray, axis: str, up: str) -> np.ndarray:
    """:func:`quaternion_to_pitch` of rotation matrices ``(n, 3, 3)`` (frame -> world)."""
    frame = imu_frame(axis, up)
    f = rotations @ frame[0]
    u_z = rotations[:, 2, :] @ frame[2]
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
    f, u = unit_axis(sensor.forward), unit_axis(sensor.up)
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


def foot_to_sensor(sagittal: np.ndarray, sensor: ForceSensorMap) -> np.ndarray:
    """``(fx, fy, fz, tx, ty, tz)`` in the sensor's frame of a foot-frame ``(F_x, F_z, M_y)``: the inverse of
    :func:`sagittal_wrench`."""
    axes = sensor_axes(sensor)
    force = np.outer(sagittal[:, 0], axes[0]) + np.outer(sagittal[:, 1], axes[1])
    return sensor.sign * np.column_stack([force, np.outer(sagittal[:, 2], axes[2])])


__all__ = [
    "foot_to_sensor",
    "imu_frame",
    "pitch_to_quaternion",
    "quaternion_to_pitch",
    "rotation_pitch",
    "sagittal_wrench",
    "sensor_axes",
    "two_point_forces",
    "unit_axis",
    "wrench_of_points",
]
