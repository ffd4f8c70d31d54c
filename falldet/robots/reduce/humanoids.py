"""The 3D humanoids of example-robot-data that falldet reduces (falldet.robots.reduce.reduction), standing.

Each spec names a URDF of the installed example-robot-data (found from its distribution, never downloaded),
the left and right hip pitch, knee and ankle pitch joints with their axis signs, and the standing posture
(documented per robot). :func:`standing` loads the model with a free-flyer root in that posture, turns its base
so the robot faces +x (left leg on +y) and moves it so the mean ankle pitch axis is at x = y = 0 and the
lowest point of both feet's collision geometry is at z = 0; it checks that the soles are level and that each
pitch joint turns about the spec's ``sign`` times +y there.
"""

from __future__ import annotations

import importlib.metadata
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from falldet.errors import ConfigError, URDFError

#: Joint pairs of the spec, in the planar chain's order of the actuated joints (schema.JOINT_NAMES).
PITCH_JOINTS: tuple[str, ...] = ("ankle", "knee", "hip")


@dataclass(frozen=True)
class HumanoidSpec:
    """How to reduce one 3D humanoid: its URDF, its leg pitch joints (left, right) and its standing posture."""

    name: str
    urdf: str  # relative to example-robot-data's robots/ directory
    hip: tuple[str, str]  # hip pitch joints (left, right)
    knee: tuple[str, str]
    ankle: tuple[str, str]  # ankle pitch joints
    #: world y component of each pitch joint's axis (ankle, knee, hip), robot facing +x, checked against the model
    signs: tuple[int, int, int]
    posture: dict[str, float] = field(default_factory=dict)  # joint name -> angle (rad); every other joint 0
    posture_note: str = ""  # where the posture comes from
    #: None: heel and toe from the feet's collision geometry (its x extent). Else the (left, right) sole frames:
    #: heel and toe at their mean x -/+ half the longest horizontal side of the left foot's collision geometry
    sole_frames: tuple[str, str] | None = None
    sole_note: str = ""


HUMANOIDS: dict[str, HumanoidSpec] = {spec.name: spec for spec in (
    HumanoidSpec(
        "talos", "talos_data/robots/talos_full_v2.urdf",
        hip=("leg_left_3_joint", "leg_right_3_joint"), knee=("leg_left_4_joint", "leg_right_4_joint"),
        ankle=("leg_left_5_joint", "leg_right_5_joint"), signs=(1, 1, 1),
        posture={"leg_left_3_joint": -0.411354, "leg_left_4_joint": 0.859395, "leg_left_5_joint": -0.448041,
                 "leg_right_3_joint": -0.411354, "leg_right_4_joint": 0.859395, "leg_right_5_joint": -0.448041,
                 "torso_2_joint": 0.006761},
        posture_note="talos_data/srdf/talos.srdf half_sitting: its leg pitch and torso pitch angles (knees bent "
                     "0.859 rad; hip + knee + ankle = 0, so the soles are level); its ankle roll -0.001708 and arm "
                     "angles are left at 0"),
    HumanoidSpec(
        "g1", "g1_description/urdf/g1_29dof_rev_1_0.urdf",
        hip=("left_hip_pitch_joint", "right_hip_pitch_joint"), knee=("left_knee_joint", "right_knee_joint"),
        ankle=("left_ankle_pitch_joint", "right_ankle_pitch_joint"), signs=(1, 1, 1),
        posture={"left_hip_pitch_joint": -0.1, "left_knee_joint": 0.3, "left_ankle_pitch_joint": -0.2,
                 "right_hip_pitch_joint": -0.1, "right_knee_joint": 0.3, "right_ankle_pitch_joint": -0.2},
        posture_note="Unitree's default standing pose of the G1 (unitree_rl_gym): hip pitch -0.1, knee 0.3, "
                     "ankle pitch -0.2 rad (slightly bent knees, soles level); no SRDF ships with the G1"),
    HumanoidSpec(
        "icub", "icub_description/robots/icub.urdf",
        hip=("l_hip_pitch", "r_hip_pitch"), knee=("l_knee", "r_knee"), ankle=("l_ankle_pitch", "r_ankle_pitch"),
        signs=(1, -1, -1),
        posture={"l_hip_pitch": 0.08725, "l_knee": -0.1745, "l_ankle_pitch": -0.08725,
                 "r_hip_pitch": 0.08725, "r_knee": -0.1745, "r_ankle_pitch": -0.08725},
        sole_frames=("l_sole", "r_sole"),
        sole_note="icub.urdf places the foot collision meshes turned 90 deg about z (their long side lies along y, "
                  "under the other foot), so only their length is used, centred on the sole frames",
        posture_note="knees bent as in icub_description/srdf/icub.srdf half_sitting (-0.1745 rad), hip and ankle "
                     "pitch at half of it so the soles are level and the pelvis upright; the SRDF's hip and ankle "
                     "roll (legs spread, not a sagittal posture) are left at 0. iCub's root frame faces -x: the "
                     "base is turned by pi about z"),
    HumanoidSpec(
        "romeo", "romeo_description/urdf/romeo.urdf",
        hip=("LHipPitch", "RHipPitch"), knee=("LKneePitch", "RKneePitch"), ankle=("LAnklePitch", "RAnklePitch"),
        signs=(1, 1, 1),
        posture={"LHipPitch": -0.3490658, "LKneePitch": 0.6981316, "LAnklePitch": -0.3490658,
                 "RHipPitch": -0.3490658, "RKneePitch": 0.6981316, "RAnklePitch": -0.3490658},
        posture_note="romeo_description/srdf/romeo.srdf half_sitting (hip -0.3490658, knee 0.6981317, ankle "
                     "-0.3490658 rad), the knee rounded down by 1e-7 rad so hip + knee + ankle = 0 (soles level)"),
)}


def humanoid_spec(name: str) -> HumanoidSpec:
    """The spec of a known humanoid; a ConfigError naming the known ones otherwise."""
    if name not in HUMANOIDS:
        raise ConfigError(f"unknown robot source '{name}'; known: {sorted(HUMANOIDS)}")
    return HUMANOIDS[name]


def robots_dir() -> Path:
    """example-robot-data's ``robots/`` directory, from the installed distribution (nothing is downloaded)."""
    candidates = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        candidates.append(Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))))
    except importlib.metadata.PackageNotFoundError:
        pass
    pinocchio_prefix = Path(pin.__file__).resolve().parents  # <prefix>/lib/pythonX.Y/site-packages/pinocchio/
    if len(pinocchio_prefix) > 4:
        candidates.append(pinocchio_prefix[4] / "share" / "example-robot-data" / "robots")
    candidates.append(Path(sys.prefix) / "share" / "example-robot-data" / "robots")
    for path in candidates:
        if path.is_dir():
            return path
    raise URDFError(f"example-robot-data is not installed (pip install example-robot-data); looked in "
                    f"{[str(p) for p in candidates]}")


# ------------------------------------------------------------------------------------ the 3D model standing
@dataclass
class Standing:
    """A 3D humanoid in its standing posture: model, geometry, data at ``q`` (placed), and its spec."""

    spec: HumanoidSpec
    path: Path
    model: pin.Model
    geometry: pin.GeometryModel
    data: pin.Data
    q: np.ndarray

    def joint(self, name: str) -> int:
        """Id of a named joint of the 3D model (a URDFError naming it if absent)."""
        if not self.model.existJointName(name):
            raise URDFError(f"{self.path.name} has no joint '{name}' (robot spec '{self.spec.name}')")
        return int(self.model.getJointId(name))

    def pair(self, kind: str) -> tuple[int, int]:
        """Joint ids (left, right) of a pitch joint kind (ankle, knee, hip)."""
        left, right = getattr(self.spec, kind)
        return self.joint(left), self.joint(right)

    def place(self, placement: pin.SE3) -> None:
        """Move the free-flyer base to ``placement`` and update the kinematics and geometry placements."""
        self.q[:7] = pin.SE3ToXYZQUAT(placement)
        pin.forwardKinematics(self.model, self.data, self.q)
        pin.updateFramePlacements(self.model, self.data)

    def foot_joints(self) -> set[int]:
        """The joints of both feet: the subtrees of the two ankle pitch joints."""
        return {int(j) for ankle in self.pair("ankle") for j in self.model.subtrees[ankle]}

    def check(self) -> None:
        """The soles are level (the feet as turned as at the neutral pose, up to the base yaw) and the signs right."""
        neutral = self.model.createData()
        q0 = pin.neutral(self.model)
        q0[3:7] = self.q[3:7]
        pin.forwardKinematics(self.model, neutral, q0)
        for ankle in self.pair("ankle"):
            relative = self.data.oMi[ankle].rotation @ neutral.oMi[ankle].rotation.T
            pitch = float(pin.rpy.matrixToRpy(relative)[1])
            if abs(pitch) > 1e-6:
                raise URDFError(f"robot '{self.spec.name}': the posture pitches the sole of "
                                f"'{self.model.names[ankle]}' by {pitch:.3g} rad (hip + knee + ankle must be 0)")
        for kind, sign in zip(PITCH_JOINTS, self.spec.signs, strict=True):
            for joint in self.pair(kind):
                axis = self.world_axis(joint)
                if not np.allclose(axis, [0.0, sign, 0.0], atol=1e-4):  # iCub: rpy rounded to 1e-6 rad
                    raise URDFError(f"robot '{self.spec.name}': joint '{self.model.names[joint]}' turns about "
                                    f"{np.round(axis, 4).tolist()} in the standing posture, not {sign:+d} y")

    def world_axis(self, joint: int) -> np.ndarray:
        """World direction of a one-axis joint's rotation axis at the current posture."""
        jac = pin.computeJointJacobian(self.model, self.data, self.q, joint)  # expressed in the joint's frame
        return self.data.oMi[joint].rotation @ jac[3:, self.model.joints[joint].idx_v]

    def geometry_extent(self, joints: set[int], axis: int) -> tuple[float, float]:
        """Lowest and highest world coordinate ``axis`` (0 x, 2 z) of the collision geometry on these joints."""
        lows, highs = [], []
        for obj in self.geometry.geometryObjects:
            if obj.parentJoint in joints:
                low, high = object_extent(obj, self.data.oMi[obj.parentJoint] * obj.placement, axis)
                lows.append(low)
                highs.append(high)
        if not lows:
            raise URDFError(f"{self.path.name}: no collision geometry on joints {sorted(joints)}")
        return min(lows), max(highs)


def object_extent(obj: pin.GeometryObject, placement: pin.SE3, axis: int) -> tuple[float, float]:
    """Exact extent of one collision object along a world axis: boxes, spheres, cylinders, capsules, meshes."""
    geom = obj.geometry
    rotation, centre = placement.rotation, placement.translation
    row = rotation[axis]  # world axis in the object's frame
    kind = type(geom).__name__
    if hasattr(geom, "vertices") and geom.num_vertices > 0:
        coords = np.asarray(geom.vertices()) @ row + centre[axis]
        return float(coords.min()), float(coords.max())
    if kind == "Box":
        half = float(np.abs(row) @ np.asarray(geom.halfSide))
    elif kind == "Sphere":
        half = float(geom.radius)
    elif kind in ("Cylinder", "Capsule"):
        along = abs(float(row[2]))  # the object's z is the cylinder's axis
        radial = float(geom.radius) * (1.0 if kind == "Capsule" else np.sqrt(max(0.0, 1.0 - along**2)))
        half = float(geom.halfLength) * along + radial
    else:
        raise URDFError(f"collision geometry '{obj.name}' of type {kind} is not supported")
    return float(centre[axis] - half), float(centre[axis] + half)


def standing(spec: HumanoidSpec, directory: Path | None = None) -> Standing:
    """Load the 3D model (free-flyer root) in the spec's posture, facing +x, ankles at x = 0, soles on z = 0."""
    root = directory or robots_dir()
    path = root / spec.urdf
    if not path.is_file():
        raise URDFError(f"URDF of robot '{spec.name}' not found: {path}")
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    geometry = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=[str(root.parents[1])])
    st = Standing(spec, path, model, geometry, model.createData(), pin.neutral(model))
    for name, angle in spec.posture.items():
        joint = model.joints[st.joint(name)]
        if joint.nq != 1:
            raise URDFError(f"posture joint '{name}' of robot '{spec.name}' is not a one-angle joint")
        st.q[joint.idx_q] = angle
    st.place(pin.SE3.Identity())
    left, right = (st.data.oMi[j].translation for j in st.pair("hip"))
    lateral = (left - right) * np.array([1.0, 1.0, 0.0])
    forward = np.cross(lateral, [0.0, 0.0, 1.0])
    yaw = float(np.arctan2(forward[1], forward[0]))
    turn = pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, -yaw), np.zeros(3))
    st.place(turn)
    ankle = np.mean([st.data.oMi[j].translation for j in st.pair("ankle")], axis=0)
    feet = st.foot_joints()
    sole = st.geometry_extent(feet, 2)[0]
    st.place(pin.SE3(turn.rotation, -np.array([ankle[0], ankle[1], sole])))
    st.check()
    return st


__all__ = ["HUMANOIDS", "PITCH_JOINTS", "HumanoidSpec", "Standing", "humanoid_spec", "object_extent", "robots_dir",
           "standing"]
