"""The state of a whole 3D robot from what it measures, through its own kinematics (Pinocchio on its URDF).

Per sample of a trajectory, from the encoders, the IMU on its link and the feet's 6-axis sensors
(:data:`falldet.schema.HUMANOID_MEASURED_COLUMNS`):

1. **Orientation**: the base's rotation from the IMU's, through the joints between the IMU's link and the base
   (``R_base = R_imu B^T`` with ``B`` the IMU link's rotation in the base frame at the measured joints); the base's
   angular velocity from the IMU's rate less what the joints between them add.
2. **Contact**: a foot carries load while its sensor's normal force is above ``on`` N, until it falls below ``off``
   (the planar estimator's thresholds, :data:`falldet.learn.estimation.CONTACT_ON` / ``CONTACT_OFF``).
3. **Leg odometry**: a loaded foot does not move. The base's velocity is minus the loaded feet's mean velocity
   with the base's linear velocity zero; its position keeps each loaded foot where it was when it came down (the
   first sample: the base above the origin, the loaded soles on z = 0). With no foot loaded it holds its last
   velocity.
4. The whole state's CoM, CoM velocity and angular momentum about the CoM (Pinocchio's centroidal momentum), the
   trunk's orientation and rate, the soles' corners and the floor's wrench on each sole in world axes.

The result is a 3D samples table (:data:`falldet.schema.HUMANOID_SAMPLES_COLUMNS`, the push unknown: 0) that
:func:`~falldet.learn.features3d.compute_features_3d` reads as it reads the truth. Rows before the first
published measurement are NaN.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pinocchio as pin

from falldet.errors import DatasetError
from falldet.learn.estimation import CONTACT_OFF, CONTACT_ON
from falldet.robots.whole import WholeBody
from falldet.schema import FEET, HUMANOID_MEASURED_COLUMNS, HUMANOID_SAMPLE_COLUMNS


def base_from_imu(model: pin.Model, data: pin.Data, imu_frame: int, quat: np.ndarray, rate: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``(R_base in the world, w_base in the base frame)`` of an IMU on frame ``imu_frame``: its orientation
    ``quat`` (x, y, z, w, in the world) and rate (its frame), brought through the joints between its link and the
    base: ``R_base = R_imu B^T``, ``w_base = B (w_imu - w_joints)`` with ``B`` the link's rotation in the base frame.
    ``data`` holds the joints' forward kinematics (base at the origin, still) with the frame's placement updated."""
    link = data.oMf[imu_frame]
    joints_rate = pin.getFrameVelocity(model, data, imu_frame, pin.LOCAL).angular
    rotation = pin.Quaternion(np.array(quat, dtype=float)).normalized().toRotationMatrix() @ link.rotation.T
    return rotation, link.rotation @ (rate - joints_rate)


class WholeEstimator:
    """The streaming estimate of one trajectory (module doc); :meth:`update` per sample."""

    def __init__(self, body: WholeBody, joints: list[str], *, on: float = CONTACT_ON, off: float = CONTACT_OFF,
                 model: pin.Model | None = None) -> None:
        self.body, self.on, self.off = body, on, off
        self.model = model if model is not None else pin.buildModelFromUrdf(str(body.urdf), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        missing = [j for j in joints if not self.model.existJointName(j)]
        if missing:
            raise DatasetError(f"joints {missing[:4]} of the samples are not in {body.urdf}")
        self.q_index = [self.model.joints[self.model.getJointId(j)].idx_q for j in joints]
        self.v_index = [self.model.joints[self.model.getJointId(j)].idx_v for j in joints]
        frames = {name: self.model.getFrameId(name) for name in (body.imu_link, body.trunk_link,
                                                                *(s.link for s in body.soles))}
        absent = [name for name, i in frames.items() if i >= self.model.nframes]
        if absent:
            raise DatasetError(f"links {absent} are not frames of {body.urdf}")
        self.imu, self.trunk = frames[body.imu_link], frames[body.trunk_link]
        self.feet = [frames[s.link] for s in body.soles]
        self.corners = [s.bottom_corners() for s in body.soles]
        self.loaded = [False, False]
        self.anchors: list[np.ndarray | None] = [None, None]
        self.position: np.ndarray | None = None
        self.velocity = np.zeros(3)
        self.t_previous: float | None = None

    def _kinematics(self, q: np.ndarray, v: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, q, v)
        pin.updateFramePlacements(self.model, self.data)

    def update(self, t: float, joints_q: np.ndarray, joints_v: np.ndarray, imu: np.ndarray,
               wrenches: np.ndarray) -> np.ndarray | None:
        """One sample (``imu``: quaternion x, y, z, w, rate, specific force; ``wrenches``: (2, 6) in the soles'
        frames) -> its row of HUMANOID_SAMPLE_COLUMNS; None while nothing is measured (NaN)."""
        if not (np.isfinite(joints_q).all() and np.isfinite(imu).all() and np.isfinite(wrenches).all()):
            return None
        model, data = self.model, self.data
        q, v = pin.neutral(model), np.zeros(model.nv)
        q[self.q_index], v[self.v_index] = joints_q, joints_v
        self._kinematics(q, v)
        rotation, v[3:6] = base_from_imu(model, data, self.imu, imu[:4], imu[4:7])
        q[3:7] = pin.Quaternion(rotation).coeffs()
        self._kinematics(q, v)  # base at the origin with its orientation and rate, not moving otherwise
        feet = [(data.oMf[f].translation.copy(), pin.getFrameVelocity(model, data, f, pin.LOCAL_WORLD_ALIGNED).linear)
                for f in self.feet]
        for i, force_z in enumerate(wrenches[:, 2]):
            self.loaded[i] = force_z > (self.off if self.loaded[i] else self.on)
            if not self.loaded[i]:
                self.anchors[i] = None
        dt = 0.0 if self.t_previous is None else t - self.t_previous
        self.t_previous = t
        stance = [i for i in range(len(FEET)) if self.loaded[i]]
        if stance:
            self.velocity = -np.mean([feet[i][1] for i in stance], axis=0)
        if self.position is None:
            lowest = min(float(((data.oMf[f].rotation @ c.T).T + data.oMf[f].translation)[:, 2].min())
                         for f, c in zip(self.feet, self.corners, strict=True))
            self.position = np.array([0.0, 0.0, -lowest])
        anchored = [i for i in stance if self.anchors[i] is not None]
        if anchored:
            self.position = np.mean([self.anchors[i] - feet[i][0] for i in anchored], axis=0)
        else:
            self.position = self.position + self.velocity * dt
        for i in stance:
            if self.anchors[i] is None:
                self.anchors[i] = self.position + feet[i][0]
        q[:3] = self.position
        v[:3] = rotation.T @ self.velocity
        return self._row(t, q, v, rotation, wrenches)

    def _row(self, t: float, q: np.ndarray, v: np.ndarray, base_rotation: np.ndarray, wrenches: np.ndarray
             ) -> np.ndarray:
        """The HUMANOID_SAMPLE_COLUMNS row of the estimated state ``q, v`` and the soles' wrenches."""
        model, data = self.model, self.data
        hg = pin.computeCentroidalMomentum(model, data, q, v)
        pin.updateFramePlacements(model, data)
        trunk = data.oMf[self.trunk]
        trunk_rate = pin.getFrameVelocity(model, data, self.trunk, pin.LOCAL_WORLD_ALIGNED).angular
        feet = []
        for i, f in enumerate(self.feet):
            placement = data.oMf[f]
            corners = (placement.rotation @ self.corners[i].T).T + placement.translation
            force = placement.rotation @ wrenches[i, :3]
            moment = placement.rotation @ wrenches[i, 3:]
            feet.append(np.concatenate([force, moment, [float(self.loaded[i])], corners[:, :2].ravel()]))
        return np.concatenate([
            [t], q[:3], q[3:7], base_rotation @ v[:3], base_rotation @ v[3:6], data.com[0], data.vcom[0],
            hg.angular, pin.Quaternion(trunk.rotation).coeffs(), trunk_rate, [0.0, 0.0], *feet])


def estimate_whole_states(samples: pd.DataFrame, body: WholeBody, *, on: float = CONTACT_ON,
                          off: float = CONTACT_OFF) -> pd.DataFrame:
    """The estimated 3D samples table (``trajectory_id`` and HUMANOID_SAMPLE_COLUMNS) of a table's measured
    columns, each trajectory estimated afresh."""
    missing = [c for c in HUMANOID_MEASURED_COLUMNS if c not in samples.columns]
    if missing:
        raise DatasetError(f"a whole robot's state estimate needs its measured columns; missing {missing[:6]} "
                           "(a data set made with sensors=ideal)")
    joints = [c[len("meas_q_"):] for c in samples.columns if c.startswith("meas_q_")]
    model = pin.buildModelFromUrdf(str(body.urdf), pin.JointModelFreeFlyer())
    imu_columns = list(HUMANOID_MEASURED_COLUMNS[:10])
    foot_columns = [[f"meas_{foot}_{n}" for n in ("fx", "fy", "fz", "mx", "my", "mz")] for foot in FEET]
    rows, ids = [], []
    for tid, group in samples.groupby("trajectory_id", sort=False):
        estimator = WholeEstimator(body, joints, on=on, off=off, model=model)
        qs = group[[f"meas_q_{j}" for j in joints]].to_numpy(dtype=float)
        vs = group[[f"meas_v_{j}" for j in joints]].to_numpy(dtype=float)
        imus = group[imu_columns].to_numpy(dtype=float)
        wrenches = np.stack([group[c].to_numpy(dtype=float) for c in foot_columns], axis=1)
        for k, t in enumerate(group["t"].to_numpy(dtype=float)):
            row = estimator.update(t, qs[k], vs[k], imus[k], wrenches[k])
            rows.append(row if row is not None else np.full(len(HUMANOID_SAMPLE_COLUMNS), np.nan))
            if row is None:
                rows[-1][0] = t
        ids.append(np.full(len(group), tid))
    out = pd.DataFrame(np.array(rows), columns=list(HUMANOID_SAMPLE_COLUMNS))
    out.insert(0, "trajectory_id", np.concatenate(ids))
    return out


__all__ = ["WholeEstimator", "base_from_imu", "estimate_whole_states"]
