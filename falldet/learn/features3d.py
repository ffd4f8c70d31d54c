"""Features of a whole 3D humanoid's state: the CoM against the support polygon, angular momenta, the capture
point's distance to the polygon's edge, the trunk's tilt; per sample of a 3D samples table
(:func:`compute_features_3d`, from the recorded CoM, momentum, feet and trunk) and from Pinocchio on the robot's
URDF for one state (:func:`state_features`, which the tests hold the table's against).

Conventions: z up, the robot facing +x at the start; the support polygon is the convex hull of the loaded
contact points' horizontal positions (the caller gives them: a foot's sole corners while it carries load).
For a state ``q, v`` (Pinocchio's free-flyer order: position, quaternion (x, y, z, w); the base's twist in
its own frame) and the contact points ``P`` (n, 3), with ``c``, ``c_dot`` the CoM and its velocity, ``m``
the mass and ``p`` the centroid of ``P``:

- ``com_to_edge``: the CoM's horizontal signed distance to the polygon's boundary (m), > 0 outside;
- ``vcom_x``, ``vcom_y``: the CoM velocity's horizontal components (m/s);
- ``L_com_x|y|z``: the angular momentum about the CoM (kg m^2/s), Pinocchio's centroidal momentum;
- ``L_cop_x|y``: about the contact centroid ``p``, ``L_com + (c - p) x m c_dot``;
- ``xcom_to_edge``: the capture point ``xi = c_xy + c_dot_xy / omega``, ``omega = sqrt(g / (c_z - p_z))``, its
  signed distance to the boundary (m), > 0 outside (the 3D ``xcom_past_edge``, in metres);
- ``edge_azimuth``: the azimuth (degrees, 0 = +x, 90 = +y) of the outward normal of the edge nearest the
  capture point: the side it is heading out of;
- ``trunk_roll``, ``trunk_pitch`` (rad): the trunk frame's z axis tilt about the world x and y axes
  (:func:`trunk_tilt`); ``v_trunk_roll``, ``v_trunk_pitch`` (rad/s): the trunk's angular velocity about them.

The table's features (:data:`FEATURES_3D`) are these, with the contact point ``p`` the centre of pressure of the
feet's wrenches on the floor (z = 0) where they carry load (else the polygon's centroid), and:

- ``L_cop_minus_L_com_x|y``: ``((c - p) x m c_dot)_x|y``, the paper's first feature about each horizontal axis;
- ``com_height``: ``c_z - p_z`` (m);
- ``xcom_past_edge``: ``xcom_to_edge`` over the sole's length (foot lengths; the planar feature of the same name
  is the same signed distance on the sole's segment), which the capture-point rule reads.

The support polygon of a sample is the hull of the sole corners of the feet whose vertical force is above
``min_load`` N (both feet when neither is: in flight the polygon is where they are): ``com_to_edge`` is against it.
The capture point (``xcom_to_edge``, ``xcom_past_edge``, ``edge_azimuth``) is against the hull of both soles
whatever their load: a lateral push unloads one foot, which comes back down; against the loaded foot alone the
capture point of the G1's safe lateral pushes went up to 1.03 foot lengths past its edge (44-50 % of them peaked
on one foot), against both soles 0.024, while every fall's passed 4.16 (docs/robots3d.md).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pinocchio as pin
from scipy.spatial import ConvexHull

from falldet.errors import DatasetError
from falldet.schema import FEET, HUMANOID_SAMPLES_COLUMNS

#: Every per-sample feature :func:`compute_features_3d` produces (module doc).
FEATURES_3D: tuple[str, ...] = (
    "L_cop_minus_L_com_x", "L_cop_minus_L_com_y", "com_to_edge", "vcom_x", "vcom_y", "vcom_z", "com_height",
    "L_com_x", "L_com_y", "L_com_z", "L_cop_x", "L_cop_y", "xcom_to_edge", "xcom_past_edge", "edge_azimuth",
    "trunk_roll", "trunk_pitch", "v_trunk_roll", "v_trunk_pitch",
)
#: m/s^2: the gravity the capture point's omega takes (the simulations' and Pinocchio's default)
GRAVITY = 9.81
#: N: a foot carries load above this vertical force
MIN_LOAD = 1.0


def support_polygon(points: np.ndarray) -> np.ndarray:
    """The convex hull's vertices (counter-clockwise, (k, 2)) of the points' horizontal positions."""
    xy = np.asarray(points, dtype=float)[:, :2]
    return xy[ConvexHull(xy).vertices]


def signed_distance(point: np.ndarray, polygon: np.ndarray) -> tuple[float, float]:
    """``(distance, azimuth)``: the point's signed distance to a convex polygon's boundary (> 0 outside) and the
    azimuth (degrees) of the outward normal of the nearest edge."""
    best = (math.inf, 0.0, 0.0)  # (|distance to the edge segment|, signed by the edge's side, normal azimuth)
    inside = True
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        edge = b - a
        normal = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)  # outward for a counter-clockwise polygon
        side = float(normal @ (point - a))
        inside &= side <= 0
        t = float(np.clip((point - a) @ edge / (edge @ edge), 0.0, 1.0))
        gap = float(np.linalg.norm(point - (a + t * edge)))
        if gap < best[0]:
            best = (gap, side, math.degrees(math.atan2(normal[1], normal[0])) % 360.0)
    return (-best[0] if inside else best[0]), best[2]


def trunk_tilt(rotation: np.ndarray) -> tuple[float, float]:
    """``(roll, pitch)`` of a frame from its rotation matrix: its z axis's tilt about the world x axis
    (``atan2(-R[1, 2], R[2, 2])``) and about the world y axis (``atan2(R[0, 2], R[2, 2])``)."""
    return math.atan2(-rotation[1, 2], rotation[2, 2]), math.atan2(rotation[0, 2], rotation[2, 2])


def state_features(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, contacts: np.ndarray,
                   trunk_frame: int, cop: np.ndarray | None = None, soles: np.ndarray | None = None
                   ) -> dict[str, float]:
    """Every feature of the module doc for one state and its loaded contact points (n >= 3, not collinear); ``p``
    is ``cop`` (3,) when given (the table's centre of pressure), else the contacts' centroid; the capture point is
    against the hull of ``soles`` (both soles' corners) when given, else of the contacts."""
    contacts = np.asarray(contacts, dtype=float)
    pin.forwardKinematics(model, data, q, v)
    hg = pin.computeCentroidalMomentum(model, data, q, v)
    com, vcom = data.com[0].copy(), data.vcom[0].copy()
    mass = float(data.mass[0])
    centroid = contacts.mean(axis=0) if cop is None else np.asarray(cop, dtype=float)
    l_com = np.asarray(hg.angular)
    l_cop = l_com + np.cross(com - centroid, mass * vcom)
    polygon = support_polygon(contacts)
    omega = math.sqrt(-float(model.gravity.linear[2]) / max(com[2] - centroid[2], 1e-3))
    xi = com[:2] + vcom[:2] / omega
    com_edge, _ = signed_distance(com[:2], polygon)
    xi_edge, azimuth = signed_distance(xi, polygon if soles is None else support_polygon(soles))
    pin.updateFramePlacements(model, data)
    rotation = data.oMf[trunk_frame].rotation
    roll, pitch = trunk_tilt(rotation)
    twist = pin.getFrameVelocity(model, data, trunk_frame, pin.LOCAL_WORLD_ALIGNED)
    return {"com_to_edge": com_edge, "vcom_x": float(vcom[0]), "vcom_y": float(vcom[1]),
            "L_com_x": float(l_com[0]), "L_com_y": float(l_com[1]), "L_com_z": float(l_com[2]),
            "L_cop_x": float(l_cop[0]), "L_cop_y": float(l_cop[1]), "xcom_to_edge": xi_edge,
            "edge_azimuth": azimuth, "trunk_roll": roll, "trunk_pitch": pitch,
            "v_trunk_roll": float(twist.angular[0]), "v_trunk_pitch": float(twist.angular[1])}


def signed_distances(points: np.ndarray, polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`signed_distance` of many points (n, 2) to one convex polygon: ``(distances, azimuths)``."""
    points = np.asarray(points, dtype=float)
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1) / np.linalg.norm(edge, axis=1, keepdims=True)
    rel = points[:, None, :] - a[None, :, :]  # (n, k, 2)
    side = np.einsum("nkj,kj->nk", rel, normal)
    t = np.clip(np.einsum("nkj,kj->nk", rel, edge) / np.einsum("kj,kj->k", edge, edge), 0.0, 1.0)
    gap = np.linalg.norm(rel - t[..., None] * edge[None], axis=2)
    nearest = gap.argmin(axis=1)
    distance = gap[np.arange(len(points)), nearest]
    azimuth = np.degrees(np.arctan2(normal[nearest, 1], normal[nearest, 0])) % 360.0
    return np.where((side <= 0).all(axis=1), -distance, distance), azimuth


def _quat_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of unit quaternions (n, 4) in (x, y, z, w) order."""
    x, y, z, w = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1)], axis=1)


def _polygon_features(corners: np.ndarray, loaded: np.ndarray, points: dict[str, np.ndarray]
                      ) -> dict[str, np.ndarray]:
    """Signed distances and nearest-edge azimuths of each named point set (n, 2) to each sample's support polygon
    (corners (n, 2, 4, 2), loaded (n, 2)); one hull per distinct polygon (a standing robot's feet do not move);
    NaN where a corner or the point is not known."""
    n = len(corners)
    use = np.where(loaded.any(axis=1, keepdims=True), loaded, True)  # in flight: both feet
    out = {f"{name}_{kind}": np.full(n, np.nan) for name in points for kind in ("distance", "azimuth")}
    known = np.isfinite(corners).all(axis=(1, 2, 3)) & np.all([np.isfinite(xy).all(axis=1) for xy in points.values()],
                                                              axis=0)  # a state estimate's rows before its first
    keys = np.round(np.where(use[:, :, None, None], corners, np.nan).reshape(n, -1), 5)
    _, group, = np.unique(np.nan_to_num(keys, nan=1e9), axis=0, return_inverse=True)
    group = np.where(known, group, -1)
    for g in np.unique(group[known]):
        rows = np.flatnonzero(group == g)
        first = rows[0]
        polygon = support_polygon(corners[first][use[first]].reshape(-1, 2))
        for name, xy in points.items():
            out[f"{name}_distance"][rows], out[f"{name}_azimuth"][rows] = signed_distances(xy[rows], polygon)
    return out


def center_of_pressure(samples: pd.DataFrame, *, min_load: float = MIN_LOAD) -> np.ndarray:
    """(n, 2): where the feet's summed floor wrench meets the floor (z = 0): with ``M`` its moment about the world
    origin (each foot's moment about its sole centre plus the centre's arm, the centre at z = 0) and ``F`` its
    force, ``p = (-M_y, M_x) / F_z``; where the feet carry no load, the centroid of both soles' corners."""
    n = len(samples)
    force, moment = np.zeros((n, 3)), np.zeros((n, 3))
    corners = []
    for foot in FEET:
        f = samples[[f"{foot}_fx", f"{foot}_fy", f"{foot}_fz"]].to_numpy(dtype=float)
        xy = np.stack([samples[[f"{foot}_c{k}_x", f"{foot}_c{k}_y"]].to_numpy(dtype=float) for k in range(4)], axis=1)
        corners.append(xy)
        centre = np.column_stack([xy.mean(axis=1), np.zeros(n)])
        force += f
        moment += samples[[f"{foot}_mx", f"{foot}_my", f"{foot}_mz"]].to_numpy(dtype=float) + np.cross(centre, f)
    bearing = force[:, 2] > min_load
    fallback = np.concatenate(corners, axis=1).mean(axis=1)
    safe_fz = np.where(bearing, force[:, 2], 1.0)
    return np.where(bearing[:, None], np.stack([-moment[:, 1], moment[:, 0]], axis=1) / safe_fz[:, None], fallback)


def compute_features_3d(samples: pd.DataFrame, *, mass: float | None = None, min_load: float = MIN_LOAD,
                        gravity: float = GRAVITY) -> pd.DataFrame:
    """``trajectory_id, t`` and every feature of :data:`FEATURES_3D` for each row of a 3D samples table; ``mass``
    (kg) the robot's (None: the median vertical floor force over ``gravity``, the weight of a robot that stands
    most of the time)."""
    missing = [c for c in HUMANOID_SAMPLES_COLUMNS if c not in samples.columns]
    if missing:
        raise DatasetError(f"the 3D features need the whole robot's samples columns; missing {missing[:6]}")
    col = {c: samples[c].to_numpy(dtype=float) for c in HUMANOID_SAMPLES_COLUMNS if c != "trajectory_id"}
    corners = np.stack([np.stack([np.stack([col[f"{foot}_c{k}_x"], col[f"{foot}_c{k}_y"]], axis=1)
                                  for k in range(4)], axis=1) for foot in FEET], axis=1)  # (n, 2, 4, 2)
    fz = np.stack([col[f"{foot}_fz"] for foot in FEET], axis=1)
    loaded = fz > min_load
    com = np.stack([col["com_x"], col["com_y"], col["com_z"]], axis=1)
    vcom = np.stack([col["vcom_x"], col["vcom_y"], col["vcom_z"]], axis=1)
    l_com = np.stack([col["L_com_x"], col["L_com_y"], col["L_com_z"]], axis=1)
    cop = center_of_pressure(samples, min_load=min_load)
    force_z = fz.sum(axis=1)
    arm = com - np.column_stack([cop, np.zeros(len(com))])
    bearing = force_z > min_load
    if mass is None:
        mass = float(np.median(force_z[bearing]) / gravity) if bearing.any() else math.nan
    transfer = np.cross(arm, mass * vcom)
    omega = np.sqrt(gravity / np.maximum(com[:, 2], 1e-3))
    xi = com[:, :2] + vcom[:, :2] / omega[:, None]
    polygon = _polygon_features(corners, loaded, {"com": com[:, :2]})
    polygon |= _polygon_features(corners, np.ones_like(loaded), {"xcom": xi})  # both soles: module doc
    foot_length = float(np.nanmedian(np.linalg.norm(corners[:, 0, 1] - corners[:, 0, 0], axis=1)))
    rotation = _quat_matrices(np.stack([col[f"trunk_q{a}"] for a in "xyzw"], axis=1))
    features = {
        "L_cop_minus_L_com_x": transfer[:, 0], "L_cop_minus_L_com_y": transfer[:, 1],
        "com_to_edge": polygon["com_distance"], "vcom_x": vcom[:, 0], "vcom_y": vcom[:, 1], "vcom_z": vcom[:, 2],
        "com_height": com[:, 2], "L_com_x": l_com[:, 0], "L_com_y": l_com[:, 1], "L_com_z": l_com[:, 2],
        "L_cop_x": l_com[:, 0] + transfer[:, 0], "L_cop_y": l_com[:, 1] + transfer[:, 1],
        "xcom_to_edge": polygon["xcom_distance"], "xcom_past_edge": polygon["xcom_distance"] / foot_length,
        "edge_azimuth": polygon["xcom_azimuth"],
        "trunk_roll": np.arctan2(-rotation[:, 1, 2], rotation[:, 2, 2]),
        "trunk_pitch": np.arctan2(rotation[:, 0, 2], rotation[:, 2, 2]),
        "v_trunk_roll": col["trunk_wx"], "v_trunk_pitch": col["trunk_wy"],
    }
    out = pd.DataFrame({"trajectory_id": samples["trajectory_id"].to_numpy(), "t": col["t"], **features})
    return out[["trajectory_id", "t", *FEATURES_3D]]


__all__ = ["FEATURES_3D", "center_of_pressure", "compute_features_3d", "signed_distance", "signed_distances",
           "state_features", "support_polygon", "trunk_tilt"]
