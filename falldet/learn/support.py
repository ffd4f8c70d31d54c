"""The support-edge quantities of the model-based fall predictors: the capture point and the centre of pressure
measured against the foot's heel and toe, in foot lengths.

The features (x forward, the toe ahead of the heel, ground forces vertical):

- ``xcom_x`` (m): the capture point, or extrapolated centre of mass, of the linear inverted
  pendulum (Pratt et al., "Capture point", Humanoids 2006; Hof, "The condition for dynamic
  stability", J. Biomech. 2005): ``xi = x_com + v_com_x / omega`` with
  ``omega = sqrt(g / (z_com - z_contact))``, the pendulum's height measured above the contact
  point (the sole's level while the foot is flat, at least 1 mm).
- ``xcom_past_edge`` (foot lengths): how far the capture point lies outside the support,
  ``max(xi - x_toe, x_heel - xi) / L`` with ``L = |p_toe - p_heel|`` the foot's length (heel to
  toe, constant for a rigid foot): > 0 past the toe or behind the heel, -1/2 at mid-foot. A
  pendulum whose capture point is past the support's edge cannot stop over that support
  with any ankle torque: it falls unless it steps or swings (Hof's margin of stability ``b``
  is ``-L * xcom_past_edge`` on the nearer side).
- ``cop_to_edge`` (foot lengths): the centre of pressure's distance to the nearer end of the
  foot, ``min(x_toe - x_cop, x_cop - x_heel) / L``, 0 while the foot rotates about its heel or
  toe (the CoP is there) and with no load at all (flight): the ZMP criterion's loss of balance
  is the CoP reaching the edge, the onset of the foot's roll.

All three are dimensionless but ``xcom_x``, so they read alike on robots of other sizes.
"""

from __future__ import annotations

import numpy as np

#: The support-edge features (:func:`support_features`), in the candidate pool of :mod:`falldet.learn.features`.
SUPPORT_FEATURES: tuple[str, ...] = ("xcom_x", "xcom_past_edge", "cop_to_edge")

#: The pendulum height (m) below which omega is taken at this height (a CoM at the sole would divide by 0).
MIN_PENDULUM_HEIGHT = 1e-3


def capture_point(com_x: np.ndarray, com_z: np.ndarray, vcom_x: np.ndarray, contact_z: np.ndarray,
                  gravity: float) -> np.ndarray:
    """``xi = x_com + v_com_x / omega``, ``omega = sqrt(g / max(z_com - z_contact, 1 mm))`` (module doc)."""
    omega = np.sqrt(gravity / np.maximum(com_z - contact_z, MIN_PENDULUM_HEIGHT))
    return com_x + vcom_x / omega


def support_features(
    xcom: np.ndarray, heel_x: np.ndarray, heel_z: np.ndarray, toe_x: np.ndarray, toe_z: np.ndarray,
    contact_x: np.ndarray, supported: np.ndarray,
) -> dict[str, np.ndarray]:
    """``xcom_x``, ``xcom_past_edge`` and ``cop_to_edge`` (module doc) per sample.

    ``contact_x`` is the contact point (the rotation point while the foot rotates, else the
    centre of pressure); ``supported`` is False where the foot carries no load (flight), where
    ``cop_to_edge`` is 0.
    """
    foot_length = np.hypot(toe_x - heel_x, toe_z - heel_z)
    past_edge = np.maximum(xcom - toe_x, heel_x - xcom) / foot_length
    to_edge = np.maximum(np.minimum(toe_x - contact_x, contact_x - heel_x), 0.0) / foot_length
    return {"xcom_x": xcom, "xcom_past_edge": past_edge,
            "cop_to_edge": np.where(supported, to_edge, 0.0)}


__all__ = ["MIN_PENDULUM_HEIGHT", "SUPPORT_FEATURES", "capture_point", "support_features"]
