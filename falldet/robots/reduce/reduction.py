"""Sagittal reduction of a 3D humanoid, at a standing posture, to falldet's planar four-link biped URDF.

The 3D model stands as :func:`falldet.robots.reduce.humanoids.standing` puts it (facing +x, ankles at x = 0, soles on
z = 0). Its bodies are split by kinematic subtree:

- foot: the subtrees of both ankle pitch joints;
- shank: the subtrees of both knees minus the feet;
- thigh: the subtrees of both hip pitch joints minus shanks and feet;
- torso: every other body (pelvis, trunk, arms, head, and the hip links above the hip pitch joint, rigid
  with the pelvis when their joints are locked).

Each segment's world-frame spatial inertias are summed (``pin.Inertia`` addition: parallel-axis terms exact);
the planar link keeps the mass, the CoM's (x, z) and the inertia about the pitch (y) axis through the CoM
(dropping the CoM's lateral y changes no inertia about a y axis). Planar joints sit at the mean (left/right)
world (x, z) of the 3D pitch joints and every link frame is world-aligned there, so q = 0 of the planar model
IS the standing posture.

Angles: with the robot facing +x each 3D pitch joint turns about ``sign`` times +y. The 3D chain runs pelvis ->
hip -> knee -> ankle -> foot, the planar one foot -> ankle -> knee -> hip -> torso, so a planar joint angle is
the relative rotation the other way round: ``q_planar = -sign (q_3d - q_standing)``. Joint limits are the two
legs' limits mapped so and intersected; torque limits the sum of the two legs' URDF efforts, velocity limits
the smaller of the two.

Points: heel and toe on the sole (z = 0 in the foot frame), at the lowest and highest x of both feet's
collision geometry (or, for a spec with ``sole_frames``, see :class:`falldet.robots.reduce.humanoids.HumanoidSpec`);
push at
the torso's CoM; knee and hip frames are the planar joints; head at the highest point of the torso segment's
collision geometry (its z) above the highest joint of the torso segment (its x).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from falldet import URDF_DIR
from falldet.errors import URDFError
from falldet.robots.reduce.humanoids import PITCH_JOINTS, HumanoidSpec, Standing, humanoid_spec, standing
from falldet.schema import LINK_NAMES

#: Where ``+experiment=reduce`` writes by default (checked in).
REDUCED_DIR = URDF_DIR / "reduced"


@dataclass(frozen=True)
class Segment:
    """One planar link: mass (kg), world CoM (x, z) at q = 0, inertia about the CoM (kg m^2), the 3D bodies summed."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray  # 3x3 about the CoM, world axes (only [1, 1], the pitch inertia, enters the planar model)
    bodies: tuple[str, ...]


@dataclass(frozen=True)
class PlanarJoint:
    """One planar joint: world (x, z) at q = 0, limits (rad), effort (N m), velocity (rad/s), and its sources."""

    xz: np.ndarray
    lower: float
    upper: float
    effort: float
    velocity: float
    sources: tuple[str, str]  # the 3D joints (left, right)
    asymmetry: float  # distance between the left and right 3D joints' (x, z) (m)
    detail: str  # the 3D joints' standing angles, limits, efforts and velocity limits, as the URDF gives them


@dataclass(frozen=True)
class Reduction:
    """The planar model of one 3D humanoid, in world coordinates at its standing posture (q = 0)."""

    spec: HumanoidSpec
    source: Path
    segments: dict[str, Segment]  # by schema.LINK_NAMES
    joints: dict[str, PlanarJoint]  # ankle, knee, hip
    heel_x: float
    toe_x: float
    head: np.ndarray
    sole_rule: str

    @property
    def mass(self) -> float:
        """Total mass (kg)."""
        return float(sum(segment.mass for segment in self.segments.values()))

    @property
    def com(self) -> np.ndarray:
        """World (x, z) of the whole body's CoM at q = 0."""
        return sum(s.mass * s.com for s in self.segments.values()) / self.mass

    def summary(self) -> str:
        """One line: mass, CoM height, foot length."""
        return (f"{self.spec.name}: mass {self.mass:.3f} kg, CoM height {self.com[1]:.4f} m, foot length "
                f"{self.toe_x - self.heel_x:.4f} m (heel {self.heel_x:+.4f}, toe {self.toe_x:+.4f} m from the ankle)")


def segment_joints(st: Standing) -> dict[str, set[int]]:
    """The 3D joints (each with its body) of each planar link, by kinematic subtree."""
    subtree = {kind: {int(j) for joint in st.pair(kind) for j in st.model.subtrees[joint]} for kind in PITCH_JOINTS}
    foot = st.foot_joints()
    shank = subtree["knee"] - foot
    thigh = subtree["hip"] - shank - foot
    torso = set(range(1, st.model.njoints)) - thigh - shank - foot
    return dict(zip(LINK_NAMES, (foot, shank, thigh, torso), strict=True))


def lump(st: Standing, joints: set[int]) -> Segment:
    """The world-frame sum of these joints' body inertias at the standing posture."""
    total = pin.Inertia.Zero()
    for joint in sorted(joints):
        total += st.data.oMi[joint].act(st.model.inertias[joint])
    if not total.mass > 0:
        raise URDFError(f"robot '{st.spec.name}': a segment has no mass (joints {sorted(joints)})")
    bodies = tuple(frame.name for frame in st.model.frames
                   if frame.type == pin.FrameType.BODY and frame.parentJoint in joints)
    return Segment(float(total.mass), total.lever[[0, 2]].copy(), total.inertia.copy(), bodies)


def planar_joint(st: Standing, kind: str, sign: int) -> PlanarJoint:
    """The planar joint of a pitch joint pair: mean position, intersected limits, summed efforts."""
    lows, highs, efforts, velocities, points, details = [], [], [], [], [], []
    for joint in st.pair(kind):
        iq, iv = st.model.joints[joint].idx_q, st.model.joints[joint].idx_v
        stand = st.q[iq]
        details.append(f"{st.model.names[joint]} at {stand:g} in [{st.model.lowerPositionLimit[iq]:g}, "
                       f"{st.model.upperPositionLimit[iq]:g}] rad, effort {st.model.effortLimit[iv]:g} N m, "
                       f"velocity {st.model.velocityLimit[iv]:g} rad/s")
        ends = sorted(-sign * (limit - stand) for limit in (st.model.lowerPositionLimit[iq],
                                                             st.model.upperPositionLimit[iq]))
        lows.append(ends[0])
        highs.append(ends[1])
        efforts.append(float(st.model.effortLimit[iv]))
        velocities.append(float(st.model.velocityLimit[iv]))
        points.append(st.data.oMi[joint].translation[[0, 2]])
    lower, upper = max(lows), min(highs)
    if not lower <= 0 <= upper:
        raise URDFError(f"robot '{st.spec.name}': the standing posture is outside the {kind} limits")
    return PlanarJoint(np.mean(points, axis=0), float(lower), float(upper), float(sum(efforts)),
                       float(min(velocities)), getattr(st.spec, kind), float(np.linalg.norm(points[0] - points[1])),
                       f"sign {sign:+d}; " + "; ".join(details))


def sole_points(st: Standing) -> tuple[float, float, str]:
    """Heel and toe x (world, relative to the ankle at x = 0) and the rule that gave them."""
    spec = st.spec
    if spec.sole_frames is None:
        low, high = st.geometry_extent(st.foot_joints(), 0)
        return low, high, "heel and toe: lowest and highest x of both feet's collision geometry"
    left = {int(j) for j in st.model.subtrees[st.pair("ankle")[0]]}
    length = max(np.subtract(*st.geometry_extent(left, axis)[::-1]) for axis in (0, 1))
    centre = float(np.mean([st.data.oMf[st.model.getFrameId(name)].translation[0] for name in spec.sole_frames]))
    rule = (f"heel and toe: mean x of the frames {list(spec.sole_frames)} -/+ half the longest horizontal side "
            f"({length:.4f} m) of the left foot's collision geometry ({spec.sole_note})")
    return centre - length / 2, centre + length / 2, rule


def head_point(st: Standing, torso: set[int]) -> np.ndarray:
    """(x, z): z the top of the torso segment's collision geometry, x that of its highest joint."""
    top = st.geometry_extent(torso, 2)[1]
    highest = max(torso, key=lambda j: st.data.oMi[j].translation[2])
    return np.array([st.data.oMi[highest].translation[0], top])


def reduce_humanoid(name: str | HumanoidSpec, directory: Path | None = None) -> Reduction:
    """The planar reduction of a known humanoid (a name of :data:`falldet.robots.reduce.humanoids.HUMANOIDS`, or a
    spec)."""
    spec = humanoid_spec(name) if isinstance(name, str) else name
    st = standing(spec, directory)
    parts = segment_joints(st)
    segments = {link: lump(st, joints) for link, joints in parts.items()}
    joints = {kind: planar_joint(st, kind, sign) for kind, sign in zip(PITCH_JOINTS, spec.signs, strict=True)}
    heel, toe, rule = sole_points(st)
    return Reduction(spec, st.path, segments, joints, heel, toe, head_point(st, parts["torso"]), rule)


__all__ = ["REDUCED_DIR", "PlanarJoint", "Reduction", "Segment", "head_point", "lump", "planar_joint",
           "reduce_humanoid", "segment_joints", "sole_points"]
