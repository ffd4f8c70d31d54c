"""Per-sample features of eq. (4) of the paper, a wider candidate pool, and their relevance.

Reads a samples table in the dataset schema (see docs / DESIGN.md section 5) and the
robot model; never touches the simulator, so logs from any source in that schema work.

Conventions: planar x-z motion, rotations about +y; the y component of a cross
product is ``(a x b)_y = a_z b_x - a_x b_z``. Angular momenta are y components
(kg m^2/s). ``L_cop`` is the angular momentum about the contact point: the rotation
point (heel in contact mode 1, toe in mode 2) while the foot rotates, otherwise the
centre of pressure from the vertical ground forces, falling back to mid-foot when the
foot is unloaded (flight, or no vertical force).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
import pinocchio as pin

from falldet.errors import DatasetError
from falldet.learn.scaling import RobotScale, feature_scales
from falldet.learn.support import SUPPORT_FEATURES, capture_point, support_features
from falldet.robots.model import Robot, center_of_pressure
from falldet.schema import Q_NAMES, V_NAMES, ContactMode

#: The seven features of eq. (4), in the paper's order.
FEATURES_MAIN: tuple[str, ...] = (
    "L_cop_minus_L_com",
    "p_com_x",
    "v_com_x",
    "toe_minus_com_x",
    "heel_minus_toe_x",
    "heel_minus_toe_z",
    "L_sum_signed",
)

#: Further candidates computed by :func:`compute_features` (joint angles and rates are copied from the samples).
FEATURES_EXTRA: tuple[str, ...] = (
    "L_com",
    "L_cop",
    "p_com_z",
    "v_com_z",
    "p_heel_x",
    "p_heel_z",
    "p_toe_x",
    "p_toe_z",
    "p_fmid_x",
    "p_fmid_z",
    "p_contact_x",
    "p_contact_z",
    "cop_x",
    "com_minus_heel_x",
    "com_minus_fmid_x",
    "com_minus_contact_x",
    "xcom_minus_toe_x",
    "xcom_minus_heel_x",
    "torso_angle",
    "v_torso_angle",
) + SUPPORT_FEATURES

#: Every feature column :func:`compute_features` produces.
FEATURES_ALL: tuple[str, ...] = FEATURES_MAIN + FEATURES_EXTRA + Q_NAMES + V_NAMES

#: Columns of the samples table the features need.
REQUIRED_COLUMNS: tuple[str, ...] = ("trajectory_id", "t") + Q_NAMES + V_NAMES + ("f_heel_z", "f_toe_z", "contact_mode")


#: Contact-mode codes as plain ints (an IntEnum member look-up costs a microsecond per online sample).
_HEEL, _TOE, _FLIGHT = int(ContactMode.HEEL), int(ContactMode.TOE), int(ContactMode.FLIGHT)


def _cross_y(ax: np.ndarray, az: np.ndarray, bx: np.ndarray, bz: np.ndarray) -> np.ndarray:
    """y component of the cross product of two vectors of the x-z plane."""
    return az * bx - ax * bz


def kinematics(q: np.ndarray, v: np.ndarray, robot: Robot) -> dict[str, np.ndarray]:
    """CoM position/velocity, L_com and heel/toe positions for each row of q, v (n, 6).

    One centroidal-momentum pass (which includes forward kinematics) and two frame
    placements per sample: the only per-sample Pinocchio work; the rest is vectorised.
    """
    model, data = robot.model, robot.data
    heel_id, toe_id = robot.frame_ids["heel"], robot.frame_ids["toe"]
    n = q.shape[0]
    com = np.empty((n, 3))
    vcom = np.empty((n, 3))
    l_com = np.empty(n)
    heel = np.empty((n, 3))
    toe = np.empty((n, 3))
    q = np.ascontiguousarray(q, dtype=float)
    v = np.ascontiguousarray(v, dtype=float)
    for i in range(n):
        hg = pin.computeCentroidalMomentum(model, data, q[i], v[i])
        l_com[i] = hg.angular[1]
        com[i] = data.com[0]
        vcom[i] = data.vcom[0]
        heel[i] = pin.updateFramePlacement(model, data, heel_id).translation
        toe[i] = pin.updateFramePlacement(model, data, toe_id).translation
    return {
        "p_com_x": com[:, 0],
        "p_com_z": com[:, 2],
        "v_com_x": vcom[:, 0],
        "v_com_z": vcom[:, 2],
        "L_com": l_com,
        "p_heel_x": heel[:, 0],
        "p_heel_z": heel[:, 2],
        "p_toe_x": toe[:, 0],
        "p_toe_z": toe[:, 2],
    }


def compute_features(samples: pd.DataFrame, robot: Robot | None = None, *, min_load: float = 1e-6) -> pd.DataFrame:
    """Per-sample feature table: ``trajectory_id, t, contact_mode`` and every name in FEATURES_ALL.

    The result has the same index and row order as ``samples``. ``min_load`` (N) is the
    total vertical force below which the foot counts as unloaded (contact point = mid-foot).
    """
    missing = [c for c in REQUIRED_COLUMNS if c not in samples.columns]
    if missing:
        raise DatasetError(f"samples table lacks columns {missing}")
    robot = robot if robot is not None else Robot.from_urdf()
    mode = samples["contact_mode"].to_numpy()
    columns = feature_columns(
        samples[list(Q_NAMES)].to_numpy(dtype=float),
        samples[list(V_NAMES)].to_numpy(dtype=float),
        samples["f_heel_z"].to_numpy(float),
        samples["f_toe_z"].to_numpy(float),
        mode,
        robot,
        min_load=min_load,
    )
    out = {"trajectory_id": samples["trajectory_id"].to_numpy(), "t": samples["t"].to_numpy(dtype=float),
           "contact_mode": mode, **columns}
    return pd.DataFrame(out, index=samples.index)


def contact_points(
    heel_x: np.ndarray, heel_z: np.ndarray, toe_x: np.ndarray, toe_z: np.ndarray, f_heel_z: np.ndarray,
    f_toe_z: np.ndarray, mode: np.ndarray, *, min_load: float = 1e-6,
) -> dict[str, np.ndarray]:
    """Mid-foot (``p_fmid_x, p_fmid_z``), the centre of pressure (``cop_x``, mid-foot when unloaded) and the
    contact point (``p_contact_x, p_contact_z``): the rotation point while the foot rotates, mid-foot in
    flight, otherwise the centre of pressure (mid-foot when unloaded)."""
    fmid_x, fmid_z = 0.5 * (heel_x + toe_x), 0.5 * (heel_z + toe_z)
    cop_x = center_of_pressure(heel_x, toe_x, f_heel_z, f_toe_z, min_load=min_load)
    # CoP height: the same force-weighted blend of the contact points' heights (ground level when flat).
    cop_z = center_of_pressure(heel_z, toe_z, f_heel_z, f_toe_z, min_load=min_load)
    loaded = np.isfinite(cop_x)
    contact_x = np.where(loaded, cop_x, fmid_x)
    contact_z = np.where(loaded, cop_z, fmid_z)
    # Rotation point while the foot rotates, mid-foot in flight (np.where, not np.select: 10x less per call online).
    heel, toe, flight = mode == _HEEL, mode == _TOE, mode == _FLIGHT
    contact_x = np.where(heel, heel_x, np.where(toe, toe_x, np.where(flight, fmid_x, contact_x)))
    contact_z = np.where(heel, heel_z, np.where(toe, toe_z, np.where(flight, fmid_z, contact_z)))
    return {"p_fmid_x": fmid_x, "p_fmid_z": fmid_z, "p_contact_x": contact_x, "p_contact_z": contact_z,
            "cop_x": np.where(loaded, cop_x, fmid_x)}


def feature_columns(
    q: np.ndarray,
    v: np.ndarray,
    f_heel_z: np.ndarray,
    f_toe_z: np.ndarray,
    mode: np.ndarray,
    robot: Robot,
    *,
    min_load: float = 1e-6,
) -> dict[str, np.ndarray]:
    """Every feature of FEATURES_ALL for the rows of q, v (n, 6), the vertical ground forces and the contact modes.

    The one implementation of the features: :func:`compute_features` (a table) and
    :class:`SampleFeatures` (one sample at a time, online) both call it.
    """
    k = kinematics(q, v, robot)
    heel_x, heel_z, toe_x, toe_z = k["p_heel_x"], k["p_heel_z"], k["p_toe_x"], k["p_toe_z"]
    points = contact_points(heel_x, heel_z, toe_x, toe_z, f_heel_z, f_toe_z, mode, min_load=min_load)
    fmid_x = points["p_fmid_x"]
    contact_x, contact_z = points["p_contact_x"], points["p_contact_z"]
    com_x, com_z, vcom_x, vcom_z, l_com = k["p_com_x"], k["p_com_z"], k["v_com_x"], k["v_com_z"], k["L_com"]
    # Angular momentum about a fixed point p: L_p = L_com + ((c - p) x m v_c)_y.
    l_cop = l_com + robot.mass * _cross_y(com_x - contact_x, com_z - contact_z, vcom_x, vcom_z)
    # Extrapolated CoM (capture point) of the linear inverted pendulum, a classic fall indicator (learn.support).
    xcom = capture_point(com_x, com_z, vcom_x, contact_z, robot.gravity)
    cop = center_of_pressure(heel_x, toe_x, f_heel_z, f_toe_z, min_load=min_load)  # finite where loaded
    supported = np.isfinite(cop) & (mode != _FLIGHT)

    out = {
        "L_cop_minus_L_com": l_cop - l_com,
        "p_com_x": com_x,
        "v_com_x": vcom_x,
        "toe_minus_com_x": toe_x - com_x,
        "heel_minus_toe_x": heel_x - toe_x,
        "heel_minus_toe_z": heel_z - toe_z,
        "L_sum_signed": (l_cop + l_com) * np.sign(com_x - fmid_x),
        "L_com": l_com,
        "L_cop": l_cop,
        "p_com_z": com_z,
        "v_com_z": vcom_z,
        "p_heel_x": heel_x,
        "p_heel_z": heel_z,
        "p_toe_x": toe_x,
        "p_toe_z": toe_z,
        **points,
        "com_minus_heel_x": com_x - heel_x,
        "com_minus_fmid_x": com_x - fmid_x,
        "com_minus_contact_x": com_x - contact_x,
        "xcom_minus_toe_x": xcom - toe_x,
        "xcom_minus_heel_x": xcom - heel_x,
        "torso_angle": q[:, 2:6].sum(axis=1),
        "v_torso_angle": v[:, 2:6].sum(axis=1),
        **support_features(xcom, heel_x, heel_z, toe_x, toe_z, contact_x, supported),
    }
    for j, name in enumerate(Q_NAMES):
        out[name] = q[:, j]
    for j, name in enumerate(V_NAMES):
        out[name] = v[:, j]
    return out


class SampleFeatures:
    """The named features of one sample at a time (the online path), by :func:`feature_columns`.

    Call it with the state ``[q, v]`` (12), the heel's and toe's vertical ground forces and
    the contact mode; it returns the features in the order of ``names``, equal to the
    row :func:`compute_features` gives for the same sample (with ``scale``, the row of
    :func:`~falldet.learn.scaling.dimensionless` of it). The robot's Pinocchio data
    is its work space (nothing carries over between calls).
    """

    def __init__(self, names: Sequence[str], robot: Robot | None = None, *, min_load: float = 1e-6,
                 scale: RobotScale | None = None) -> None:
        self.names = tuple(names)
        unknown = [n for n in self.names if n not in FEATURES_ALL]
        if unknown or not self.names:
            raise DatasetError(f"features must be a non-empty list of known features, unknown: {unknown}")
        self.robot = robot if robot is not None else Robot.from_urdf()
        self.min_load = float(min_load)
        self._nq = len(Q_NAMES)
        self._divisor = feature_scales(self.names, scale) if scale is not None else None

    def __call__(self, state: np.ndarray, f_heel_z: float, f_toe_z: float, mode: int) -> np.ndarray:
        q = state[None, : self._nq]
        v = state[None, self._nq :]
        columns = feature_columns(q, v, np.array([f_heel_z], dtype=float), np.array([f_toe_z], dtype=float),
                                  np.array([mode]), self.robot, min_load=self.min_load)
        row = np.array([columns[name][0] for name in self.names])
        return row / self._divisor if self._divisor is not None else row


def lead_time_samples(features_df: pd.DataFrame, trajectories: pd.DataFrame) -> pd.DataFrame:
    """Samples of falling trajectories with their remaining lead time ``t_fall - t`` (column ``lead_time``)."""
    falls = trajectories.loc[trajectories["fell"].astype(bool), ["trajectory_id", "t_fall"]]
    merged = features_df.merge(falls, on="trajectory_id", how="inner")
    merged["lead_time"] = merged["t_fall"] - merged["t"]
    return merged[merged["lead_time"] >= 0]


def feature_relevance(
    features_df: pd.DataFrame,
    trajectories: pd.DataFrame,
    features: Sequence[str] | None = None,
    *,
    t_min: float | None = None,
) -> pd.DataFrame:
    """Distance correlation of each feature with the remaining lead time, over falling trajectories.

    Returns columns ``feature, dcor`` sorted by decreasing dcor (the paper's criterion
    for picking eq. (4)). ``t_min`` drops earlier samples (e.g. the 2 s transient).
    Constant features get dcor 0.
    """
    import dcor  # imported here: its first import compiles numba kernels for seconds

    features = list(features) if features is not None else [f for f in FEATURES_ALL if f in features_df.columns]
    data = lead_time_samples(features_df, trajectories)
    if t_min is not None:
        data = data[data["t"] >= t_min]
    if len(data) < 2:
        raise DatasetError("feature_relevance needs at least two samples of falling trajectories")
    lead = data["lead_time"].to_numpy(dtype=float)
    rows = []
    for name in features:
        x = data[name].to_numpy(dtype=float)
        value = 0.0 if np.ptp(x) == 0 else float(dcor.distance_correlation(x, lead, method="avl"))
        rows.append((name, value))
    out = pd.DataFrame(rows, columns=["feature", "dcor"])
    return out.sort_values("dcor", ascending=False, kind="stable").reset_index(drop=True)


__all__ = [
    "FEATURES_ALL",
    "FEATURES_EXTRA",
    "FEATURES_MAIN",
    "REQUIRED_COLUMNS",
    "SampleFeatures",
    "compute_features",
    "contact_points",
    "feature_columns",
    "feature_relevance",
    "kinematics",
    "lead_time_samples",
]
