"""Features of a whole 3D humanoid's state (issue 28): the CoM against the support polygon, angular momenta,
the capture point's distance to the polygon's edge, the trunk's tilt, from Pinocchio on the robot's URDF.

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
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull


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
                   trunk_frame: int) -> dict[str, float]:
    """Every feature of the module doc for one state and its loaded contact points (n >= 3, not collinear)."""
    contacts = np.asarray(contacts, dtype=float)
    pin.forwardKinematics(model, data, q, v)
    hg = pin.computeCentroidalMomentum(model, data, q, v)
    com, vcom = data.com[0].copy(), data.vcom[0].copy()
    mass = float(data.mass[0])
    centroid = contacts.mean(axis=0)
    l_com = np.asarray(hg.angular)
    l_cop = l_com + np.cross(com - centroid, mass * vcom)
    polygon = support_polygon(contacts)
    omega = math.sqrt(-float(model.gravity.linear[2]) / max(com[2] - centroid[2], 1e-3))
    xi = com[:2] + vcom[:2] / omega
    com_edge, _ = signed_distance(com[:2], polygon)
    xi_edge, azimuth = signed_distance(xi, polygon)
    pin.updateFramePlacements(model, data)
    rotation = data.oMf[trunk_frame].rotation
    roll, pitch = trunk_tilt(rotation)
    twist = pin.getFrameVelocity(model, data, trunk_frame, pin.LOCAL_WORLD_ALIGNED)
    return {"com_to_edge": com_edge, "vcom_x": float(vcom[0]), "vcom_y": float(vcom[1]),
            "L_com_x": float(l_com[0]), "L_com_y": float(l_com[1]), "L_com_z": float(l_com[2]),
            "L_cop_x": float(l_cop[0]), "L_cop_y": float(l_cop[1]), "xcom_to_edge": xi_edge,
            "edge_azimuth": azimuth, "trunk_roll": roll, "trunk_pitch": pitch,
            "v_trunk_roll": float(twist.angular[0]), "v_trunk_pitch": float(twist.angular[1])}


__all__ = ["signed_distance", "state_features", "support_polygon", "trunk_tilt"]
