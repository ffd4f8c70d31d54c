"""A whole robot's recordings read through its own kinematics (Pinocchio on its URDF, docs/logs.md "Whole robots").

A recording names its sensors by the URDF: every joint by name, the IMU by the link it is bolted to, each foot's
force/torque sensor by its frame. :class:`RobotKinematics` checks those names against the URDF (one line for a joint
or frame the URDF lacks, an IMU link that does not hang from the base through the recorded joints, a wrench frame
that does not move with a foot) and turns the readings into what the estimators read:

- a foot sensor's wrench (about its frame's origin, in its axes) into the floor's wrench on the sole plate, in the
  sole's frame about its centre: a rigid transform fixed by the URDF, since the sensor moves with the foot;
- the IMU's orientation and rate into the base's (pelvis's), through the joints between the IMU's link and the base
  at the measured angles: ``R_base = R_imu B^T``, ``w_base = B (w_imu - w_joints)`` with ``B`` the IMU link's
  rotation in the base frame;
- for a planar model (a robot reduced by :mod:`falldet.robots.reduce`), the planar signals: each planar joint from
  the two legs' pitch joints as the reduction defines it, the planar torso angle the pelvis's pitch from its
  standing pitch (so a torso joint above the pelvis, Talos's ``torso_2_joint``, stays out of the foot angle), and
  the heel and toe forces of the sole wrenches about the point of the sole under the ankle.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from falldet.errors import ConfigError
from falldet.learn.estimation3d import base_from_imu
from falldet.robots.reduce.humanoids import humanoid_spec
from falldet.robots.whole import WholeBody
from falldet.schema import FEET, JOINT_NAMES


def _moved(rotation: np.ndarray, translation: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """Wrenches ``(n, 6)`` (force, moment about the source origin, source axes) in a target frame in which the
    source frame has ``rotation`` and origin ``translation``: ``f' = R f``, ``m' = R m + p x f'``."""
    force = wrench[:, :3] @ rotation.T
    return np.column_stack([force, wrench[:, 3:] @ rotation.T + np.cross(translation, force)])


class RobotKinematics:
    """A whole robot's URDF with a free-flyer base, and the body's soles, for reading its sensors (module doc)."""

    def __init__(self, body: WholeBody, model: pin.Model | None = None) -> None:
        self.body = body
        self.model = model if model is not None else pin.buildModelFromUrdf(str(body.urdf), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        self.source = body.urdf.name
        self.sole_frames = [self.frame_id(s.link, f"the {foot} sole") for foot, s in zip(FEET, body.soles,
                                                                                          strict=True)]

    # names against the URDF

    def frame_id(self, name: str, what: str) -> int:
        """The URDF frame ``name``; a ConfigError naming ``what`` it was for when the URDF has none."""
        if not self.model.existFrame(name):
            raise ConfigError(f"{what}: {self.source} has no link or frame '{name}'")
        return self.model.getFrameId(name)

    def joint_names(self) -> list[str]:
        """The URDF's movable joints, in the model's order (the base's free flyer excluded)."""
        return [str(n) for n in self.model.names[2:]]

    def check_joints(self, names: Sequence[str], what: str) -> None:
        """Every name is a joint of the URDF (a ConfigError listing those it lacks)."""
        unknown = [n for n in names if not self.model.existJointName(n) or self.model.getJointId(n) < 2]
        if unknown:
            raise ConfigError(f"{what}: {self.source} has no joint {unknown[:4]}")

    def chain_joints(self, frame: int) -> list[str]:
        """The movable joints from the base down to ``frame``'s joint (base first)."""
        joints, j = [], self.model.frames[frame].parentJoint
        while j > 1:
            joints.append(str(self.model.names[j]))
            j = self.model.parents[j]
        return joints[::-1]

    def check_imu(self, link: str, recorded: Sequence[str] | None, what: str) -> None:
        """The IMU's link is a frame that hangs from the base, through joints the recording carries (not checked
        for ``recorded`` None: a map, before any recording is read)."""
        frame = self.frame_id(link, what)
        if self.model.frames[frame].parentJoint == 0:
            raise ConfigError(f"{what}: {link} is fixed to the world in {self.source}, not connected to the robot's "
                              "base")
        if recorded is None:
            return
        missing = [j for j in self.chain_joints(frame) if j not in set(recorded)]
        if missing:
            raise ConfigError(f"{what}: {link} is connected to the base through joints {missing[:4]} that the "
                              "recording does not carry, so the base's orientation cannot be read from it")

    def check_legs(self, recorded: Sequence[str], what: str) -> None:
        """The recording carries every joint between the base and each sole (the leg odometry needs them)."""
        have = set(recorded)
        for foot, frame in zip(FEET, self.sole_frames, strict=True):
            missing = [j for j in self.chain_joints(frame) if j not in have]
            if missing:
                raise ConfigError(f"{what}: no joint {missing[:4]} between the base and the {foot} sole: every leg "
                                  "joint must be recorded")

    def check_wrench_frames(self, frames: Sequence[str], what: str) -> None:
        """One frame per foot (left, right), each moving with that foot's sole."""
        if len(frames) != len(FEET):
            raise ConfigError(f"{what}: one force/torque frame per foot (left, right), got {list(frames)}")
        for foot, name, sole in zip(FEET, frames, self.sole_frames, strict=True):
            joint = self.model.frames[self.frame_id(name, f"{what} ({foot} foot)")].parentJoint
            sole_joint = self.model.frames[sole].parentJoint
            if joint != sole_joint:
                sole_link = self.model.frames[sole].name
                raise ConfigError(f"{what}: the {foot} foot's sensor frame {name} is off the feet: it moves with joint "
                                  f"{self.model.names[joint]}, the {foot} sole ({sole_link}) with "
                                  f"{self.model.names[sole_joint]}")

    # conversions

    def _in_sole(self, frame: str, foot: int) -> tuple[np.ndarray, np.ndarray]:
        """(rotation, origin) of a frame on a foot in that sole's link frame about the sole's centre."""
        link, sensor = self.model.frames[self.sole_frames[foot]], self.model.frames[self.model.getFrameId(frame)]
        relative = link.placement.inverse() * sensor.placement  # both on the same joint: fixed by the URDF
        return relative.rotation, relative.translation - np.asarray(self.body.soles[foot].centre)

    def sensor_to_sole(self, frame: str, foot: int, wrench: np.ndarray) -> np.ndarray:
        """A foot sensor's readings ``(n, 6)`` as the floor's wrench on the sole, sole axes, about its centre."""
        rotation, origin = self._in_sole(frame, foot)
        return _moved(rotation, origin, wrench)

    def sole_to_sensor(self, frame: str, foot: int, wrench: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`sensor_to_sole`: sole-centre wrenches as the sensor of ``frame`` reads them."""
        rotation, origin = self._in_sole(frame, foot)
        return _moved(rotation.T, -rotation.T @ origin, wrench)

    def configuration(self, names: Sequence[str]) -> tuple[list[int], list[int]]:
        """The q and v indices of joints ``names`` in the model."""
        ids = [self.model.getJointId(n) for n in names]
        return [self.model.joints[i].idx_q for i in ids], [self.model.joints[i].idx_v for i in ids]

    def base_attitude(self, names: Sequence[str], q: np.ndarray, v: np.ndarray, imu_link: str, quats: np.ndarray,
                      rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(R_base (n, 3, 3) in the world, w_base (n, 3) in the base frame)`` from the IMU on ``imu_link``
        (orientation quaternions ``(x, y, z, w)`` and rates in its frame) and the joints ``names`` at ``q``, ``v``."""
        model, data = self.model, self.data
        frame = model.getFrameId(imu_link)
        iq, iv = self.configuration(names)
        full_q, full_v = pin.neutral(model), np.zeros(model.nv)
        rotations, omegas = np.empty((len(q), 3, 3)), np.empty((len(q), 3))
        for k in range(len(q)):
            full_q[iq], full_v[iv] = q[k], v[k]
            pin.forwardKinematics(model, data, full_q, full_v)
            pin.updateFramePlacement(model, data, frame)
            rotations[k], omegas[k] = base_from_imu(model, data, frame, quats[k], rates[k])
        return rotations, omegas


def base_pitch(rotations: np.ndarray) -> np.ndarray:
    """The pitch (rad) of base orientations ``(n, 3, 3)``: of its forward axis (x) about its left (y), z up
    (:func:`falldet.logs.ros.frames.rotation_pitch`)."""
    from falldet.logs.ros.frames import rotation_pitch

    return rotation_pitch(rotations, "y", "z")


class PlanarReading:
    """A reduced robot's planar signals from its whole robot's recording (module doc): the reduction's planar joints,
    the pelvis pitch from its standing pitch, heel and toe forces about the sole's point under the ankle."""

    def __init__(self, kinematics: RobotKinematics) -> None:
        self.kin = kinematics
        spec = humanoid_spec(kinematics.body.name)
        #: planar joint -> ((left, right) pitch joints, planar sign, their standing angle): the reduction's
        #: q_planar = -sign (mean - standing), its chain running foot -> torso where the URDF's runs pelvis -> foot
        self.joints = {name: (pair, -float(sign), [float(spec.posture.get(j, 0.0)) for j in pair])
                       for name, pair, sign in zip(JOINT_NAMES, (spec.ankle, spec.knee, spec.hip), spec.signs,
                                                   strict=True)}
        model, data = kinematics.model, kinematics.data
        q = pin.neutral(model)
        for joint, angle in spec.posture.items():
            q[model.joints[model.getJointId(joint)].idx_q] = angle
        pin.framesForwardKinematics(model, data, q)
        sole = data.oMf[kinematics.sole_frames[0]].rotation  # standing: the left sole flat, the base over it
        self.standing_pitch = float(base_pitch((sole.T)[None])[0])
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        self.ankle_points = [self._under_ankle(foot, joint) for foot, joint in enumerate(spec.ankle)]

    def _under_ankle(self, foot: int, ankle: str) -> np.ndarray:
        """The point of the sole's bottom under the ankle pitch joint, in the sole link's frame about its centre
        (the kinematics' data at a configuration: the foot's geometry does not depend on it)."""
        kin, model, data = self.kin, self.kin.model, self.kin.data
        ankle_in_sole = data.oMf[kin.sole_frames[foot]].inverse() * data.oMi[model.getJointId(ankle)]
        plate = kin.body.soles[foot]
        centre = np.asarray(plate.centre)
        return np.array([ankle_in_sole.translation[0] - centre[0], ankle_in_sole.translation[1] - centre[1],
                         -plate.half[2]])

    def required_joints(self) -> list[str]:
        """The pitch joints the planar joints are made of."""
        return [j for pair, _, _ in self.joints.values() for j in pair]

    def joint_columns(self, angles: dict[str, np.ndarray], rates: dict[str, np.ndarray] | None
                      ) -> dict[str, np.ndarray]:
        """``meas_<joint>`` (and ``meas_v_<joint>`` with rates) of the legs' pitch joints' readings."""
        out = {}
        for name, (pair, sign, standing) in self.joints.items():
            out[f"meas_{name}"] = sign * np.mean([angles[j] - s for j, s in zip(pair, standing, strict=True)], axis=0)
            if rates is not None:
                out[f"meas_v_{name}"] = sign * np.mean([rates[j] for j in pair], axis=0)
        return out

    def torso(self, rotations: np.ndarray, omegas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(meas_imu_pitch, meas_imu_rate)``: the pelvis's pitch from standing and its rate about its left axis."""
        return base_pitch(rotations) - self.standing_pitch, omegas[:, 1]

    def sole_points(self, sole_wrenches: Sequence[np.ndarray], heel_x: float, toe_x: float) -> np.ndarray:
        """``(heel x, heel z, toe x, toe z)``, both feet summed, of each foot's sole wrench (sole axes about its
        centre) about the sole's point under the ankle: the two-point decomposition along the sole."""
        from falldet.logs.ros.frames import two_point_forces

        total = 0.0
        for wrench, point in zip(sole_wrenches, self.ankle_points, strict=True):
            force = wrench[:, :3]
            moment = wrench[:, 3:] - np.cross(point, force)  # about the point under the ankle
            total = total + two_point_forces(np.column_stack([force[:, 0], force[:, 2], moment[:, 1]]), (0.0, 0.0),
                                             heel_x, toe_x)
        return np.asarray(total)


__all__ = ["PlanarReading", "RobotKinematics", "base_pitch"]
