"""State estimation from the measured columns alone (``sensors=realistic``): what a real robot knows.

:func:`estimate_states` turns a samples table with :data:`falldet.schema.MEASURED_COLUMNS`
into a table with the *true* samples' column names (``trajectory_id, t``, the six q and
six v names, the four ground forces, ``contact_mode``), so that
:func:`falldet.learn.features.compute_features` runs on it unchanged. It reads only the
measured columns, the nominal robot model (the foot's heel and toe points) and the time
column; never the true states nor the simulator's contact mode.

- **Contact mode**, from the vertical ground forces at heel and toe (the sensors' foot-frame
  readings rotated to the world frame with the estimated foot angle: at a steep tilt the
  sole-normal component of a pivot's reaction can even be negative), each point with a
  hysteresis: it counts as touching once its force exceeds ``on`` (default 15 N) and as
  lifted once it falls below ``off`` (8 N). The on level is above the noise plus offset of
  a lifted point (1 N and 2 N per channel in conf/sensors/realistic.yaml: within about
  +-9 N at 3 sigma), so a lifted point does not flicker back on. Both points touching is flat, one a pivot about
  it, none flight.
- **Foot angle** = IMU pitch - (ankle + knee + hip) (the torso's absolute angle minus the
  joint angles); its rate = IMU rate - the measured joint rates.
- **Foot position** by leg odometry: each touching point is held fixed on the ground
  (``z = 0``) where it touched down, and the foot's origin follows from the anchors and the
  foot angle (the mean over the anchored points when both touch). A point that touches
  down is anchored where the foot's kinematics put it at that sample. In flight the
  origin is held. The world frame is the foot's pose at the first sample (origin at
  ``x = 0``, touching points on the ground), as in the simulator's standing start.
- **Foot velocity** from the contact constraint: a touching point does not move, so with
  its Jacobian ``J_c = [I_2, dR/dtheta r_c, 0]`` (the contact points are on the foot, the
  floating base, so the joint columns are zero) ``v_base = -(dR/dtheta r_c) theta_dot``
  (the mean over touching points; zero in flight).
- **Ground forces**: the same rotated readings (offsets are not known and stay in).

:class:`StreamingEstimator` is the one implementation, a sample at a time (the online
detector block runs it); :func:`estimate_states` runs it over each trajectory of a table.
The first logged sample of a trajectory carries no measurement yet (the sensors publish one
sample late, NaN before their first sample); offline it takes the estimate of the first
row with a measurement.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from falldet.errors import DatasetError
from falldet.robots.model import Robot, foot_to_world
from falldet.schema import CONTACT_FORCE_COLUMNS, MEASURED_COLUMNS, Q_NAMES, V_NAMES, ContactMode

#: Default contact thresholds (N) on the vertical ground force of a point.
CONTACT_ON = 15.0
CONTACT_OFF = 8.0

#: Mode codes per (heel touching, toe touching).
_MODE = {(True, True): int(ContactMode.FLAT), (True, False): int(ContactMode.HEEL),
         (False, True): int(ContactMode.TOE), (False, False): int(ContactMode.FLIGHT)}

#: The estimated sample :class:`StreamingEstimator` returns: the true samples' names, in this order.
ESTIMATE_COLUMNS: tuple[str, ...] = (*Q_NAMES, *V_NAMES, *CONTACT_FORCE_COLUMNS, "contact_mode")


def _touches(touching: bool, force: float, on: float, off: float) -> bool:
    """The hysteresis of one contact point: on above ``on``, off below ``off``."""
    return force > off if touching else force > on


def _check_thresholds(on: float, off: float) -> None:
    if not off < on:
        raise DatasetError(f"contact thresholds need off < on, got off={off}, on={on}")


def contact_hysteresis(force: np.ndarray, *, on: float = CONTACT_ON, off: float = CONTACT_OFF) -> np.ndarray:
    """Whether a point touches, sample by sample, from its vertical force: on above ``on``, off below ``off``.

    The first sample decides by ``on``. Raises DatasetError unless ``off < on``.
    """
    _check_thresholds(on, off)
    out = np.empty(len(force), dtype=bool)
    touching = False
    for i, f in enumerate(np.asarray(force, dtype=float).tolist()):
        touching = _touches(touching, f, on, off)
        out[i] = touching
    return out


class StreamingEstimator:
    """The estimator one measurement at a time (the one implementation; :func:`estimate_states` runs it per row).

    ``update(measurement)`` takes one row of :data:`MEASURED_COLUMNS` and returns the estimated
    sample (:data:`ESTIMATE_COLUMNS`), or None for a row without measurement (NaN: the
    sensors have not published yet), which leaves the estimate unchanged. The hysteresis
    and the odometry's anchors live on the instance: make one per trajectory (the online
    detector block makes it in its context).
    """

    def __init__(self, robot: Robot | None = None, *, on: float = CONTACT_ON, off: float = CONTACT_OFF) -> None:
        _check_thresholds(on, off)
        robot = robot if robot is not None else Robot.from_urdf()
        self.on, self.off = float(on), float(off)
        heel, toe = robot.foot_points()
        self.points = (tuple(heel.tolist()), tuple(toe.tolist()))
        self.touching = [False, False]
        self.anchors: list[tuple[float, float] | None] = [None, None]
        self.origin = [0.0, 0.0]  # x = 0: the world frame is the foot at the first sample

    def update(self, measurement: np.ndarray) -> np.ndarray | None:
        m = np.asarray(measurement, dtype=float).tolist()
        if any(math.isnan(value) for value in m):
            return None
        ankle, knee, hip, v_ankle, v_knee, v_hip, pitch, pitch_rate, hx, hz, tx, tz = m
        angle = pitch - (ankle + knee + hip)
        rate = pitch_rate - (v_ankle + v_knee + v_hip)
        c, s = math.cos(angle), math.sin(angle)
        forces = (*foot_to_world(hx, hz, c, s), *foot_to_world(tx, tz, c, s))
        self.touching = [_touches(self.touching[0], forces[1], self.on, self.off),
                         _touches(self.touching[1], forces[3], self.on, self.off)]
        # Each point's offset from the foot origin in the world frame, R(angle) r, and d/dangle of it, (z, -x).
        arms = [foot_to_world(rx, rz, c, s) for rx, rz in self.points]
        darms = [(z, -x) for x, z in arms]
        touching = [j for j in (0, 1) if self.touching[j]]
        anchors = self.anchors
        for j in (0, 1):
            if j not in touching:
                anchors[j] = None
        held = [j for j in touching if anchors[j] is not None]
        if held:
            self.origin = self._origin(held, arms)
        for j in touching:
            if anchors[j] is None:  # touch-down: anchored on the ground below where the kinematics put it
                anchors[j] = (self.origin[0] + arms[j][0], 0.0)
        velocity = (0.0, 0.0)  # held in flight
        if touching:
            self.origin = self._origin(touching, arms)
            # J_c v = 0 for a touching point: v_base = -(dR/dangle r) rate, the mean over the touching points
            velocity = (-rate * sum(darms[j][0] for j in touching) / len(touching),
                        -rate * sum(darms[j][1] for j in touching) / len(touching))
        mode = _MODE[self.touching[0], self.touching[1]]
        return np.array([self.origin[0], self.origin[1], angle, ankle, knee, hip, velocity[0], velocity[1], rate,
                         v_ankle, v_knee, v_hip, *forces, mode])

    def _origin(self, points: list[int], arms: list[tuple[float, float]]) -> list[float]:
        """The foot origin that puts these points on their anchors (the mean over them)."""
        anchors = self.anchors
        return [sum(anchors[j][0] - arms[j][0] for j in points) / len(points),
                sum(anchors[j][1] - arms[j][1] for j in points) / len(points)]


def estimate_states(samples: pd.DataFrame, robot: Robot | None = None, *, on: float = CONTACT_ON,
                    off: float = CONTACT_OFF) -> pd.DataFrame:
    """The estimated samples table (``trajectory_id, t``, q, v, ground forces, ``contact_mode``) from measurements.

    Same index and row order as ``samples``; rows of a trajectory must be in time order.
    A :class:`StreamingEstimator` per trajectory; leading rows without measurement take the
    estimate of the first row with one. Raises DatasetError if a measured column is missing.
    """
    missing = [c for c in ("trajectory_id", "t", *MEASURED_COLUMNS) if c not in samples.columns]
    if missing:
        raise DatasetError(f"state estimation needs the measured columns (sensors=realistic); the samples lack "
                           f"{missing}")
    robot = robot if robot is not None else Robot.from_urdf()
    _check_thresholds(on, off)
    measured = samples[list(MEASURED_COLUMNS)].to_numpy(dtype=float)
    times = samples["t"].to_numpy(dtype=float)
    values = np.full((len(samples), len(ESTIMATE_COLUMNS)), np.nan)
    for trajectory, rows in samples.groupby("trajectory_id", sort=False).indices.items():
        if not np.all(np.diff(times[rows]) > 0):
            raise DatasetError(f"trajectory {trajectory}: samples are not in increasing time order")
        estimator = StreamingEstimator(robot, on=on, off=off)
        first = None
        for i in rows.tolist():
            row = estimator.update(measured[i])
            if row is None:
                if first is not None:
                    raise DatasetError(f"trajectory {trajectory} has a row without measurement at t = {times[i]} s, "
                                       "after its first measurement")
                continue
            if first is None:
                first = i
                values[rows[: np.searchsorted(rows, i)]] = row  # the leading rows without measurement
            values[i] = row
        if first is None:
            raise DatasetError(f"trajectory {trajectory} has no measurement at all (columns {list(MEASURED_COLUMNS)})")
    out = pd.DataFrame(values[:, :-1], columns=list(ESTIMATE_COLUMNS[:-1]), index=samples.index)
    out.insert(0, "t", times)
    out.insert(0, "trajectory_id", samples["trajectory_id"].to_numpy())
    out["contact_mode"] = values[:, -1].astype(np.int8)
    return out


__all__ = [
    "CONTACT_OFF",
    "CONTACT_ON",
    "ESTIMATE_COLUMNS",
    "StreamingEstimator",
    "contact_hysteresis",
    "estimate_states",
]
