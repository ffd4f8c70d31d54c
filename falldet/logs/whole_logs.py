"""The log format of a whole 3D robot (docs/logs.md, "Whole robots"): every sensor named by the robot's URDF.

A whole robot's log table has ``trajectory_id``, ``t`` (s, strictly increasing) and, per sample,

- ``meas_q_<joint>`` (rad, or m for a prismatic joint) for every joint it records, by URDF name, and optionally
  ``meas_v_<joint>`` (rad/s) for all of them (without them the rates are filtered from the encoders, as the
  sensors of a ``sensors=realistic`` run do);
- ``meas_imu_<link>_{qx,qy,qz,qw}``: the orientation of the IMU's URDF link in a world frame with z up (any
  heading), ``_{wx,wy,wz}`` its angular rate (rad/s) and ``_{ax,ay,az}`` its specific force (m/s^2, about +9.81 up
  at rest), both in the link's axes;
- ``meas_ft_<frame>_{fx,fy,fz,mx,my,mz}`` for each foot (left first): the floor's wrench on the foot (N, N m) in the
  axes of the force/torque sensor's URDF frame, about its origin.

:func:`layout_of` reads which joints, link and frames a table names; :func:`measured_samples` turns the table into
the measured columns of a data set (:data:`falldet.schema.HUMANOID_MEASURED_COLUMNS`: the feet in the soles' frames)
that the state estimate (:mod:`falldet.learn.estimation3d`) reads, through :class:`falldet.logs.kinematics.
RobotKinematics`; :func:`planar_log` turns it into a reduced planar robot's log; :func:`samples_to_whole_logs` writes a
data set in the format.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from falldet.errors import DatasetError
from falldet.logs.kinematics import PlanarReading, RobotKinematics
from falldet.logs.plausibility import check_angles
from falldet.logs.tables import LogSet, check_times, check_values
from falldet.logs.whole_plausibility import check_standing, check_tilt, first_rows, joint_bounds
from falldet.schema import FEET, HUMANOID_MEASURED_COLUMNS, JOINT_NAMES, LOG_INDEX_COLUMNS, LOG_ROBOT_COLUMN

#: The IMU's fields (orientation, rate, specific force) and a wrench's, as the columns' suffixes.
IMU_FIELDS: tuple[str, ...] = ("qx", "qy", "qz", "qw", "wx", "wy", "wz", "ax", "ay", "az")
WRENCH_FIELDS: tuple[str, ...] = ("fx", "fy", "fz", "mx", "my", "mz")


def imu_columns(link: str) -> list[str]:
    """The IMU's columns of a log whose IMU is on URDF link ``link``."""
    return [f"meas_imu_{link}_{f}" for f in IMU_FIELDS]


def wrench_columns(frame: str) -> list[str]:
    """A foot sensor's columns of a log, its URDF frame ``frame``."""
    return [f"meas_ft_{frame}_{f}" for f in WRENCH_FIELDS]


@dataclass(frozen=True)
class WholeLayout:
    """What a whole robot's log records: its joints, whether their rates, the IMU's link, the feet's frames."""

    joints: tuple[str, ...]
    rates: bool
    imu_link: str
    frames: tuple[str, str]

    @property
    def columns(self) -> list[str]:
        """The measured columns, in the format's order."""
        return [*(f"meas_q_{j}" for j in self.joints), *((f"meas_v_{j}" for j in self.joints) if self.rates else ()),
                *imu_columns(self.imu_link), *(c for f in self.frames for c in wrench_columns(f))]

    def check(self, kin: RobotKinematics, what: str) -> None:
        """The names against the URDF: known joints, the IMU hanging from the base through recorded joints, every
        leg joint recorded, a sensor frame on each foot (one-line ConfigErrors)."""
        kin.check_joints(self.joints, what)
        kin.check_imu(self.imu_link, self.joints, f"{what}, the IMU")
        kin.check_legs(self.joints, what)
        kin.check_wrench_frames(self.frames, f"{what}, the feet's force/torque sensors")


def _names(columns: Sequence[str], prefix: str, suffix: str) -> list[str]:
    """The names between ``prefix`` and ``suffix`` of the columns that have both."""
    return [c[len(prefix):-len(suffix)] for c in columns if c.startswith(prefix) and c.endswith(suffix)
            and len(c) > len(prefix) + len(suffix)]


def layout_of(columns: Sequence[str], source: str) -> WholeLayout:
    """The layout a table's columns follow (module doc); a DatasetError naming ``source`` and what is missing."""
    joints = [c[len("meas_q_"):] for c in columns if c.startswith("meas_q_")]
    if not joints:
        raise DatasetError(f"{source} has no joint column meas_q_<joint>: a whole robot's log names every joint "
                           "by its URDF name (docs/logs.md)")
    rated = [j for j in joints if f"meas_v_{j}" in columns]
    if rated and len(rated) != len(joints):
        raise DatasetError(f"{source} has the rates of joints {rated[:3]} but not of "
                           f"{[j for j in joints if j not in rated][:3]}: give all of them or none")
    links = _names(columns, "meas_imu_", "_qw")
    if len(links) != 1:
        raise DatasetError(f"{source} names {len(links)} IMU links {links[:3]} (columns meas_imu_<link>_qw); a log "
                           "has one IMU")
    frames = _names(columns, "meas_ft_", "_fz")
    if len(frames) != len(FEET):
        raise DatasetError(f"{source} names the force/torque frames {frames} (columns meas_ft_<frame>_fz); a log has "
                           "one per foot, the left first")
    layout = WholeLayout(tuple(joints), bool(rated), links[0], (frames[0], frames[1]))
    missing = [c for c in layout.columns if c not in columns]
    if missing:
        raise DatasetError(f"{source} lacks columns {missing[:4]}")
    return layout


def check_whole_logs(logs: LogSet, period: float, kin: RobotKinematics) -> WholeLayout:
    """Every check of a whole robot's logs: the layout and its names against the URDF, finite values, the
    times' order, rate and holes, an outcome for every trajectory; returns the layout."""
    layout = layout_of(list(logs.samples.columns), "the logs")
    layout.check(kin, "the logs")
    check_values(logs.samples, layout.columns)
    check_times(logs.samples, period)
    check_plausible(logs.samples, layout, kin)
    if logs.outcomes is not None:
        missing = np.setdiff1d(logs.trajectory_ids, logs.outcomes["trajectory_id"].to_numpy())
        if missing.size:
            raise DatasetError(f"the outcomes table has no row for trajectories {missing[:5].tolist()} of the logs")
    return layout


def check_plausible(samples: pd.DataFrame, layout: WholeLayout, kin: RobotKinematics) -> None:
    """Units and frames against the URDF (:mod:`falldet.logs.whole_plausibility`): the joints within their limits,
    standing the soles' load the weight and the IMU's specific force gravity, the base upright through the IMU."""
    check_angles(samples, joint_bounds(kin, layout.joints))
    imu = samples[imu_columns(layout.imu_link)].to_numpy(dtype=float)
    check_standing(samples, sum(w[:, 2] for w in sole_wrenches(samples, layout, kin)), imu[:, 7:10], kin)
    first = first_rows(samples)
    q = samples[[f"meas_q_{j}" for j in layout.joints]].to_numpy(dtype=float)[first]
    rotations, _ = kin.base_attitude(layout.joints, q, np.zeros_like(q), layout.imu_link, imu[first, :4],
                                     imu[first, 4:7])
    check_tilt(samples, rotations)


def sole_wrenches(table: pd.DataFrame, layout: WholeLayout, kin: RobotKinematics) -> list[np.ndarray]:
    """Each foot's ``(n, 6)`` floor wrench on its sole, sole axes about its centre, from its sensor's columns."""
    return [kin.sensor_to_sole(frame, foot, table[wrench_columns(frame)].to_numpy(dtype=float))
            for foot, frame in enumerate(layout.frames)]


def measured_samples(table: pd.DataFrame, layout: WholeLayout, kin: RobotKinematics) -> pd.DataFrame:
    """``trajectory_id, t`` and a data set's measured columns (IMU as on its link, feet in the soles' frames about
    their centres, ``meas_q_`` / ``meas_v_`` by joint) of a log with rates."""
    out = {c: table[c].to_numpy() for c in LOG_INDEX_COLUMNS}
    for name, column in zip(HUMANOID_MEASURED_COLUMNS[:10], imu_columns(layout.imu_link), strict=True):
        out[name] = table[column].to_numpy(dtype=float)
    for foot, wrench in zip(FEET, sole_wrenches(table, layout, kin), strict=True):
        for j, field in enumerate(WRENCH_FIELDS):
            out[f"meas_{foot}_{field}"] = wrench[:, j]
    for kind in ("q", "v"):
        for joint in layout.joints:
            out[f"meas_{kind}_{joint}"] = table[f"meas_{kind}_{joint}"].to_numpy(dtype=float)
    return pd.DataFrame(out)


#: The columns :func:`with_chain_rates` adds: the rates of the joints between the base and the IMU, at the log's rate.
CHAIN_RATE_PREFIX = "chain_v_"


def encoder_differences(table: pd.DataFrame, q: np.ndarray) -> np.ndarray:
    """Each trajectory's joint rates as backward differences of its encoders ``q`` at the table's times (0 at its
    first sample)."""
    rates = np.zeros_like(q)
    t = table["t"].to_numpy(dtype=float)
    for index in table.groupby("trajectory_id", sort=False).indices.values():
        rates[index[1:]] = np.diff(q[index], axis=0) / np.diff(t[index])[:, None]
    return rates


def with_chain_rates(samples: pd.DataFrame, layout: WholeLayout, kin: RobotKinematics
                     ) -> tuple[pd.DataFrame, list[str]]:
    """The log with ``chain_v_<joint>`` for each joint between the base and the IMU: backward differences of its
    encoder at the log's own rate, before any resampling. They take the joints' motion out of the gyro's rate
    (:func:`planar_log`): unfiltered, they lag it by half a log interval (0.5 ms at a robot's 1 kHz, 15 ms at
    33 Hz), where a low-passed rate would lag by its filter too and read as the pelvis turning at a push."""
    chain = kin.chain_joints(kin.frame_id(layout.imu_link, "the IMU"))
    q = samples[[f"meas_q_{j}" for j in chain]].to_numpy(dtype=float)
    columns = [f"{CHAIN_RATE_PREFIX}{j}" for j in chain]
    rates = pd.DataFrame(encoder_differences(samples, q), columns=columns, index=samples.index)
    return pd.concat([samples, rates], axis=1), columns


def planar_log(table: pd.DataFrame, layout: WholeLayout, kin: RobotKinematics, foot_points: tuple[float, float]
               ) -> pd.DataFrame:
    """A reduced planar robot's measured samples (the index columns and the planar measured columns, rates
    included) of a whole robot's log held at the model's instants, with rates: its joints, torso and feet through
    the whole URDF (:class:`~falldet.logs.kinematics.PlanarReading`). The rates of the joints between the IMU and
    the pelvis (:func:`with_chain_rates`' columns, computed here from ``table`` when it has none) take their motion
    out of the pelvis's rate."""
    planar = PlanarReading(kin)
    missing = [j for j in planar.required_joints() if j not in layout.joints]
    if missing:
        raise DatasetError(f"the recording has no joint {missing[:4]}, which the planar joints are made of")
    if not layout.rates:
        raise DatasetError("a planar reading of a whole robot's log needs its joint rates (filtered from the encoders "
                           "at the model's period when the log has none)")
    angles = {j: table[f"meas_q_{j}"].to_numpy(dtype=float) for j in layout.joints}
    rates = {j: table[f"meas_v_{j}"].to_numpy(dtype=float) for j in layout.joints}
    imu = table[imu_columns(layout.imu_link)].to_numpy(dtype=float)
    q = np.column_stack([angles[j] for j in layout.joints])
    if not any(c.startswith(CHAIN_RATE_PREFIX) for c in table.columns):
        table, _ = with_chain_rates(table, layout, kin)
    v = np.zeros_like(q)  # the IMU's frame moves with the joints of its chain only
    for i, joint in enumerate(layout.joints):
        if f"{CHAIN_RATE_PREFIX}{joint}" in table.columns:
            v[:, i] = table[f"{CHAIN_RATE_PREFIX}{joint}"].to_numpy(dtype=float)
    rotations, omegas = kin.base_attitude(layout.joints, q, v, layout.imu_link, imu[:, :4], imu[:, 4:7])
    pitch, pitch_rate = planar.torso(rotations, omegas)
    columns = {c: table[c].to_numpy() for c in LOG_INDEX_COLUMNS if c in table.columns}
    columns |= planar.joint_columns(angles, rates)
    columns |= {"meas_imu_pitch": pitch, "meas_imu_rate": pitch_rate}
    points = planar.sole_points(sole_wrenches(table, layout, kin), *foot_points)
    for j, column in enumerate(("meas_f_heel_x", "meas_f_heel_z", "meas_f_toe_x", "meas_f_toe_z")):
        columns[column] = points[:, j]
    order = [*(c for c in LOG_INDEX_COLUMNS if c in table.columns), *(f"meas_{j}" for j in JOINT_NAMES),
             *(f"meas_v_{j}" for j in JOINT_NAMES),
             "meas_imu_pitch", "meas_imu_rate", "meas_f_heel_x", "meas_f_heel_z", "meas_f_toe_x", "meas_f_toe_z"]
    return pd.DataFrame(columns)[order]


def samples_to_whole_logs(samples: pd.DataFrame, kin: RobotKinematics, frames: tuple[str, str], *,
                          robot: str | None = None) -> pd.DataFrame:
    """A whole robot's data set (``sensors=realistic``) in the log format: the IMU on the body's link, each foot's
    wrench as the sensor of ``frames`` reads it, every joint; the leading rows without a measurement left out."""
    missing = [c for c in HUMANOID_MEASURED_COLUMNS if c not in samples.columns]
    if missing:
        raise DatasetError(f"the samples lack the measured columns {missing[:3]}: use sensors=realistic")
    joints = [c[len("meas_q_"):] for c in samples.columns if c.startswith("meas_q_")]
    kept = samples[np.isfinite(samples[list(HUMANOID_MEASURED_COLUMNS)].to_numpy(dtype=float)).all(axis=1)]
    out = {c: kept[c].to_numpy() for c in LOG_INDEX_COLUMNS}
    out |= {f"meas_q_{j}": kept[f"meas_q_{j}"].to_numpy(dtype=float) for j in joints}
    out |= {f"meas_v_{j}": kept[f"meas_v_{j}"].to_numpy(dtype=float) for j in joints}
    for name, column in zip(HUMANOID_MEASURED_COLUMNS[:10], imu_columns(kin.body.imu_link), strict=True):
        out[column] = kept[name].to_numpy(dtype=float)
    for foot, (side, frame) in enumerate(zip(FEET, frames, strict=True)):
        sole = kept[[f"meas_{side}_{f}" for f in WRENCH_FIELDS]].to_numpy(dtype=float)
        out |= dict(zip(wrench_columns(frame), kin.sole_to_sensor(frame, foot, sole).T, strict=True))
    frame_out = pd.DataFrame(out)
    return frame_out.assign(**{LOG_ROBOT_COLUMN: robot}) if robot is not None else frame_out


__all__ = [
    "IMU_FIELDS",
    "WRENCH_FIELDS",
    "CHAIN_RATE_PREFIX",
    "WholeLayout",
    "check_plausible",
    "check_whole_logs",
    "encoder_differences",
    "imu_columns",
    "layout_of",
    "measured_samples",
    "planar_log",
    "samples_to_whole_logs",
    "with_chain_rates",
    "sole_wrenches",
    "wrench_columns",
]
