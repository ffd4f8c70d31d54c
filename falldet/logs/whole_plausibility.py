"""Plausibility of a whole robot's log (docs/logs.md, "Whole robots"): units and frames checked against its URDF.

The planar format's rules (:mod:`falldet.logs.plausibility`) carried to a whole robot, with the same bounds: every
joint angle against its URDF limits; over each trajectory's first :data:`~falldet.logs.plausibility.STANDING_SPAN`
seconds (standing, before any push) the soles' normal forces against the robot's weight, the IMU's specific force
against gravity, and the base's tilt read through the IMU's chain (a world frame with z down, or an IMU named on
the wrong link, tilts it by far more than a standing robot leans). Beyond a warning bound a warning, beyond the
error bound a one-line DatasetError naming file, trajectory and row.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd
import pinocchio as pin

from falldet.errors import DatasetError
from falldet.logs.kinematics import RobotKinematics
from falldet.logs.plausibility import (
    FOOT_ERROR,
    FOOT_WARN,
    WEIGHT_ERROR,
    WEIGHT_WARN,
    log_row,
    standing,
)

log = logging.getLogger(__name__)


def joint_bounds(kin: RobotKinematics, joints: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    """``meas_q_<joint>`` -> the joint's URDF limits (rad), for the joints with finite limits."""
    bounds = {}
    for joint in joints:
        q = kin.model.joints[kin.model.getJointId(joint)].idx_q
        lo, hi = float(kin.model.lowerPositionLimit[q]), float(kin.model.upperPositionLimit[q])
        if math.isfinite(lo) and math.isfinite(hi) and lo < hi:
            bounds[f"meas_q_{joint}"] = (lo, hi)
    return bounds


def _judge(samples: pd.DataFrame, at: int, what: str, ratio: float, cause: str) -> None:
    """A warning for a ratio outside [1/WEIGHT_WARN, WEIGHT_WARN], a DatasetError outside [1/WEIGHT_ERROR, ...]."""
    if 1 / WEIGHT_WARN <= ratio <= WEIGHT_WARN:
        return
    message = f"{what}, {ratio:.3g} times: {cause}"
    if not 1 / WEIGHT_ERROR <= ratio <= WEIGHT_ERROR:
        raise DatasetError(f"{log_row(samples, at)}: {message} (refused outside [{1 / WEIGHT_ERROR:g}, "
                           f"{WEIGHT_ERROR:g}] times, docs/logs.md)")
    log.warning("logs: %s: %s", log_row(samples, at), message)


def check_standing(samples: pd.DataFrame, sole_normal: np.ndarray, accel: np.ndarray, kin: RobotKinematics) -> None:
    """The standing soles' load against the weight and the IMU's specific force against gravity."""
    frame = samples[["trajectory_id", "t"]].assign(_load=sole_normal, _accel=np.linalg.norm(accel, axis=1))
    stand = standing(frame, ["_load", "_accel"])
    weight = float(pin.computeTotalMass(kin.model)) * 9.81
    for _, row in stand.iterrows():
        load = float(row["_load"]) / weight
        _judge(samples, int(row["_at"]), f"the soles' normal force is {row['_load']:.4g} N while "
               f"standing, against the robot's weight {weight:.4g} N", load,
               "kN instead of N?" if 3e-4 < load < 3e-3 else "a sensor's scale, sign or frame, or another robot?")
        g = float(row["_accel"]) / 9.81
        _judge(samples, int(row["_at"]), f"the IMU's specific force is {row['_accel']:.4g} m/s^2 "
               "while standing, against gravity's 9.81", g,
               "g instead of m/s^2?" if 0.07 < g < 0.14 else "the accelerometer's scale?")


def check_tilt(samples: pd.DataFrame, rotations: np.ndarray) -> None:
    """The base's tilt from upright at each trajectory's first sample: refused beyond FOOT_ERROR rad."""
    tilt = np.arccos(np.clip(rotations[:, 2, 2], -1.0, 1.0))
    worst = int(np.argmax(tilt))
    if tilt[worst] <= FOOT_WARN:
        return
    what = (f"at its first sample the base is tilted {tilt[worst]:.3g} rad from upright, read through the IMU's "
            "chain: an IMU orientation not in a world frame with z up (z down?), or the IMU on another link?")
    first = first_rows(samples)[worst]
    if tilt[worst] > FOOT_ERROR:
        raise DatasetError(f"{log_row(samples, int(first))}: {what} (refused beyond {FOOT_ERROR:g} rad, docs/logs.md)")
    log.warning("logs: %s: %s", log_row(samples, int(first)), what)


def first_rows(samples: pd.DataFrame) -> np.ndarray:
    """The index of each trajectory's first row."""
    ids = samples["trajectory_id"].to_numpy()
    return np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])


__all__ = ["check_standing", "check_tilt", "first_rows", "joint_bounds"]
