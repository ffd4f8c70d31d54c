"""Plausibility of a log's values (docs/logs.md, "Plausibility"): units and signs checked against the robot.

A log can pass every format check (:mod:`falldet.logs.tables`) and still be in the wrong units: joint angles in
degrees, forces in kN, a flipped sign. :func:`check_plausible` compares it with what the robot can do and does at
rest: each angle against its joint's limits (the URDF's, Pinocchio's ``lowerPositionLimit`` /
``upperPositionLimit``; the IMU pitch and foot angle against +-pi), and over each trajectory's first
:data:`STANDING_SPAN` seconds (standing, before any push) heel + toe normal force against the robot's weight and
the IMU pitch against ``ankle + knee + hip`` (the foot flat). Beyond a warning bound it logs a warning naming the
column and the likely cause; beyond the error bound it raises a one-line DatasetError naming file, trajectory,
row and column. Without a robot only the robot-free checks run (angles against +-pi, forces' signs, the pitch).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from falldet.errors import DatasetError
from falldet.robots.model import Robot
from falldet.schema import JOINT_NAMES

log = logging.getLogger(__name__)

#: The first seconds of each trajectory taken as standing still (before any push; falldet's pushes come after
#: its 2 s transient cut).
STANDING_SPAN = 0.5
#: An angle this far (rad) beyond its limit warns (~6 deg: a real joint's overshoot, an encoder's offset) ...
ANGLE_WARN = 0.1
#: ... and this far (rad, ~57 deg) is refused: no joint of a robot gets there; degrees do at once.
ANGLE_ERROR = 1.0
#: Standing heel + toe normal force over the robot's weight m g: outside [1/WEIGHT_WARN, WEIGHT_WARN] warns ...
WEIGHT_WARN = 1.35
#: ... and outside [1/WEIGHT_ERROR, WEIGHT_ERROR] (or negative) is refused: kN read as N gives 0.001.
WEIGHT_ERROR = 4.0
#: A standing normal force (heel or toe) below -NEGATIVE_FORCE_SHARE m g (or -NEGATIVE_FORCE N without a robot)
#: warns: the ground only pushes.
NEGATIVE_FORCE_SHARE = 0.05
NEGATIVE_FORCE = 15.0
#: Standing (heel and toe above STANDING_FORCE N), the foot angle pitch - (ankle + knee + hip) beyond FOOT_WARN rad
#: warns (the bags' first-sample check in logs.ros.read uses the same two) and beyond FOOT_ERROR rad (~29 deg) is
#: refused.
STANDING_FORCE = 15.0
FOOT_WARN = 0.1
FOOT_ERROR = 0.5


def log_row(samples: pd.DataFrame, i: int) -> str:
    """``log FILE, trajectory T, row R`` of the i-th sample: where a message points."""
    return (f"log {samples['_file'].iat[i]}, trajectory {samples['trajectory_id'].iat[i]}, "
            f"row {samples['_row'].iat[i]}")


def angle_bounds(robot: Robot | None, sensing: str) -> dict[str, tuple[float, float]]:
    """Each angle column of a log of ``sensing`` and its limits (rad): the joints' from the robot's URDF (+-pi
    without a robot), the IMU pitch's and foot angle's +-pi."""
    prefix = "meas_" if sensing == "realistic" else ""
    bounds = {f"{prefix}{j}": (-math.pi, math.pi) for j in JOINT_NAMES}
    if robot is not None:
        m = robot.model
        for j in JOINT_NAMES:
            q = m.joints[m.getJointId(j)].idx_q
            bounds[f"{prefix}{j}"] = (float(m.lowerPositionLimit[q]), float(m.upperPositionLimit[q]))
    bounds["meas_imu_pitch" if sensing == "realistic" else "foot_angle"] = (-math.pi, math.pi)
    return bounds


def _angle_cause(values: np.ndarray, lo: float, hi: float) -> str:
    """The likely cause of angles beyond [lo, hi]."""
    def fits(x: np.ndarray) -> bool:
        return bool(np.all((x >= lo - ANGLE_WARN) & (x <= hi + ANGLE_WARN)))

    if fits(-values):
        return "a flipped sign?"
    if fits(np.deg2rad(values)):
        return "degrees instead of radians?"
    return "an offset, or another robot's log?"


def check_angles(samples: pd.DataFrame, bounds: dict[str, tuple[float, float]]) -> None:
    """Every angle column within its limits: a warning beyond ANGLE_WARN rad, a DatasetError beyond ANGLE_ERROR."""
    for column, (lo, hi) in bounds.items():
        if column not in samples.columns:
            continue
        values = samples[column].to_numpy(dtype=float)
        excess = np.maximum(lo - values, values - hi)
        i = int(np.argmax(excess))
        if excess[i] <= ANGLE_WARN:
            continue
        where = (f"column {column} reaches {float(values[i]):.4g} rad, {float(excess[i]):.3g} rad beyond its "
                 f"limits [{lo:.4g}, {hi:.4g}]: {_angle_cause(values, lo, hi)}")
        if excess[i] > ANGLE_ERROR:
            raise DatasetError(f"{log_row(samples, i)}: {where} (refused beyond {ANGLE_ERROR:g} rad, docs/logs.md)")
        n = int(samples.loc[excess > ANGLE_WARN, "trajectory_id"].nunique())
        log.warning("logs: %s (%d trajectories; at %s; warned beyond %g rad)", where, n, log_row(samples, i),
                    ANGLE_WARN)


def standing(samples: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    """Per trajectory, the medians of ``columns`` over its first STANDING_SPAN s and ``_at``: its first row."""
    t = samples["t"].to_numpy(dtype=float)
    groups = samples.groupby("trajectory_id", sort=False)
    start = groups["t"].transform("first").to_numpy(dtype=float)
    first = samples[t - start <= STANDING_SPAN + 1e-9]
    out = first.groupby("trajectory_id", sort=False)[columns].median()
    rows = groups.indices
    return out.assign(_at=[int(rows[tid][0]) for tid in out.index])


def check_forces(samples: pd.DataFrame, robot: Robot | None, sensing: str) -> None:
    """Standing heel + toe normal force against the robot's weight, and each one's sign (see the bounds)."""
    heel, toe = ("meas_f_heel_z", "meas_f_toe_z") if sensing == "realistic" else ("f_heel_z", "f_toe_z")
    stand = standing(samples, [heel, toe])
    weight = robot.mass * robot.gravity if robot is not None else None
    floor = NEGATIVE_FORCE_SHARE * weight if weight is not None else NEGATIVE_FORCE
    for column in (heel, toe):
        low = stand[column] < -floor
        if low.any():
            tid = stand.index[low][0]
            log.warning("logs: column %s is %.4g N while standing (the median of trajectory %s's first %g s; %d "
                        "trajectories below -%.3g N): a flipped sign? the ground only pushes the foot up", column,
                        stand.at[tid, column], tid, STANDING_SPAN, int(low.sum()), floor)
    if weight is None:
        return
    ratio = (stand[heel] + stand[toe]) / weight
    values = ratio.to_numpy(dtype=float)
    off = np.where(values > 0, np.abs(np.log(np.where(values > 0, values, 1.0))), np.inf)
    worst = ratio.index[int(np.argmax(off))]
    r = float(ratio[worst])
    if 1 / WEIGHT_WARN <= r <= WEIGHT_WARN:
        return
    negative = [c for c in (heel, toe) if stand.at[worst, c] < 0]
    cause = ("a flipped sign?" if len(negative) == 2 else f"a flipped sign of {negative[0]}?" if negative else
             "kN instead of N?" if 3e-4 < r < 3e-3 else
             "another robot's log, a force sensor's scale or offset, or not standing at its start?")
    what = (f"heel + toe normal force ({heel} + {toe}) is {r * weight:.4g} N over the first {STANDING_SPAN:g} s "
            f"(standing), {r:.3g} times the robot's weight {weight:.4g} N: {cause}")
    if not 1 / WEIGHT_ERROR <= r <= WEIGHT_ERROR:
        raise DatasetError(f"{log_row(samples, int(stand.at[worst, '_at']))}: {what} (refused outside "
                           f"[{1 / WEIGHT_ERROR:g}, {WEIGHT_ERROR:g}] times, docs/logs.md)")
    n = int(((ratio < 1 / WEIGHT_WARN) | (ratio > WEIGHT_WARN)).sum())
    log.warning("logs: trajectory %s: %s (%d trajectories outside [%.3g, %.3g] times)", worst, what, n,
                1 / WEIGHT_WARN, WEIGHT_WARN)


def check_pitch(samples: pd.DataFrame) -> None:
    """Standing with heel and toe loaded, the IMU pitch against ankle + knee + hip (the foot flat)."""
    joints = [f"meas_{j}" for j in JOINT_NAMES]
    stand = standing(samples, ["meas_imu_pitch", *joints, "meas_f_heel_z", "meas_f_toe_z"])
    stand = stand[(stand["meas_f_heel_z"] > STANDING_FORCE) & (stand["meas_f_toe_z"] > STANDING_FORCE)]
    if stand.empty:
        return
    pitch, chain = stand["meas_imu_pitch"], stand[joints].sum(axis=1)
    foot = pitch - chain
    worst = foot.abs().idxmax()
    angle = float(foot[worst])
    if abs(angle) <= FOOT_WARN:
        return
    fits = {"a flipped sign?": -pitch - chain, **{f"a flipped sign of {j}?": foot + 2 * stand[j] for j in joints},
            "degrees instead of radians?": np.deg2rad(pitch) - chain + np.inf * (pitch.abs() < math.pi / 2)}
    cause = next((k for k, v in fits.items() if float(v.abs().max()) <= FOOT_WARN / 2),
                 "an IMU offset or axis, or a joint's sign or offset?")
    what = (f"standing (heel and toe loaded, its first {STANDING_SPAN:g} s), meas_imu_pitch {float(pitch[worst]):.4g} "
            f"rad and the joints' sum {float(chain[worst]):.4g} rad put the foot at {angle:.3g} rad, not flat: {cause}")
    if abs(angle) > FOOT_ERROR:
        raise DatasetError(f"{log_row(samples, int(stand.at[worst, '_at']))}: {what} (refused beyond {FOOT_ERROR:g} "
                           "rad, docs/logs.md)")
    n = int((foot.abs() > FOOT_WARN).sum())
    log.warning("logs: trajectory %s: %s (%d trajectories beyond %g rad)", worst, what, n, FOOT_WARN)


def check_plausible(samples: pd.DataFrame, robot: Robot | None, sensing: str) -> None:
    """All plausibility checks of checked (finite, time-ordered) log samples of ``sensing`` for ``robot``."""
    check_angles(samples, angle_bounds(robot, sensing))
    check_forces(samples, robot, sensing)
    if sensing == "realistic":
        check_pitch(samples)


__all__ = [
    "ANGLE_ERROR",
    "ANGLE_WARN",
    "FOOT_ERROR",
    "FOOT_WARN",
    "STANDING_SPAN",
    "WEIGHT_ERROR",
    "WEIGHT_WARN",
    "angle_bounds",
    "check_angles",
    "check_forces",
    "check_pitch",
    "check_plausible",
    "log_row",
    "standing",
]
