"""The biped's model: URDF -> Pinocchio, named frames and the kinematic quantities.

Everything here is a pure function of (q, v) or of logged contact forces, so the
learning side can compute its features from a samples table without the simulator.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from falldet.errors import URDFError
from falldet.robots.packaged import DEFAULT_URDF
from falldet.robots.urdf_contract import check_contract, parse_urdf
from falldet.schema import LINK_NAMES

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class Robot:
    """A loaded biped: Pinocchio model, a scratch data, and frame ids by name."""

    model: pin.Model
    data: pin.Data
    frame_ids: dict[str, int]
    urdf_path: Path

    @classmethod
    def from_urdf(cls, path: str | Path | None = None) -> Robot:
        """Load the URDF (default: the packaged ``biped4.urdf``) and check it against the contract of
        :mod:`falldet.robots.urdf_contract` (docs/robots.md)."""
        urdf_path = Path(path) if path is not None else DEFAULT_URDF
        if not urdf_path.is_file():
            raise URDFError(f"URDF file not found: {urdf_path}")
        model = parse_urdf(urdf_path)  # one URDFError line for a file urdfdom cannot read, its own lines in it
        frame_ids = check_contract(model, urdf_path)  # one URDFError line per missing or wrong piece
        return cls(model=model, data=model.createData(), frame_ids=frame_ids, urdf_path=urdf_path)

    def link_joint(self, link: str) -> int:
        """Index of the joint whose body is the URDF link ``link`` (its inertia is ``model.inertias[index]``)."""
        if link not in LINK_NAMES or not self.model.existFrame(link):
            raise URDFError(f"no link named '{link}' in {self.urdf_path} (links: {list(LINK_NAMES)})")
        frame = self.model.frames[self.model.getFrameId(link)]
        if not np.allclose(frame.placement.homogeneous, np.eye(4)):
            raise URDFError(f"link '{link}' of {self.urdf_path} is not at its joint's frame; cannot vary its inertia")
        return int(frame.parentJoint)

    def varied(self, mass_scale: Mapping[str, float], com_offset: Mapping[str, np.ndarray]) -> Robot:
        """A copy with each named link's mass scaled and its CoM moved (link frame, m); ``self`` is unchanged.

        A new Pinocchio Model (and a fresh Data) with modified inertias: the rotational
        inertia about the CoM scales with the mass (same radius of gyration). Total mass,
        CoM, momenta and the dynamics of the copy all follow. Links not named keep theirs.
        """
        model = pin.Model(self.model)
        for link in {*mass_scale, *com_offset}:
            scale = float(mass_scale.get(link, 1.0))
            if not scale > 0:
                raise URDFError(f"mass scale of link '{link}' must be > 0, got {scale}")
            joint = self.link_joint(link)
            old = model.inertias[joint]
            offset = np.asarray(com_offset.get(link, np.zeros(3)), dtype=float).reshape(3)
            model.inertias[joint] = pin.Inertia(old.mass * scale, old.lever + offset, old.inertia * scale)
        return Robot(model=model, data=model.createData(), frame_ids=dict(self.frame_ids), urdf_path=self.urdf_path)

    @cached_property
    def mass(self) -> float:
        """Total mass (kg), the sum of the model's link masses (read once: the online features use it)."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    # ----------------------------------------------------------------- geometry
    @cached_property
    def gravity(self) -> float:
        """Magnitude of gravity (m/s^2), from the model (read once: the online features use it every sample)."""
        return float(-self.model.gravity.linear[2])

    def foot_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Heel and toe positions in the foot frame (x, z)."""
        heel = self.model.frames[self.frame_ids["heel"]].placement.translation
        toe = self.model.frames[self.frame_ids["toe"]].placement.translation
        return heel[[0, 2]].copy(), toe[[0, 2]].copy()

    def frame_xz(self, q: np.ndarray, name: str) -> np.ndarray:
        """World (x, z) of a named frame."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame_ids[name]).translation[[0, 2]].copy()

    def points_xz(self, q: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
        """World (x, z) of several frames, one row each (one kinematics pass)."""
        pin.forwardKinematics(self.model, self.data, q)
        out = np.empty((len(names), 2))
        for i, name in enumerate(names):
            out[i] = pin.updateFramePlacement(self.model, self.data, self.frame_ids[name]).translation[[0, 2]]
        return out

    # ------------------------------------------------------------ mass properties
    def com(self, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """CoM position and velocity in the plane (x, z)."""
        if v is None:
            v = np.zeros(self.model.nv)
        pin.centerOfMass(self.model, self.data, q, v)
        return self.data.com[0][[0, 2]].copy(), self.data.vcom[0][[0, 2]].copy()

    def angular_momentum_com(self, q: np.ndarray, v: np.ndarray) -> float:
        """Angular momentum about the CoM, y component (kg m^2/s)."""
        h = pin.computeCentroidalMomentum(self.model, self.data, q, v)
        return float(h.angular[1])

    def angular_momentum_about(self, q: np.ndarray, v: np.ndarray, point_xz: np.ndarray) -> float:
        """Angular momentum about a fixed point of the plane, y component.

        L_p = L_com + ((c - p) x m v_c)_y with (a x b)_y = a_z b_x - a_x b_z.
        """
        l_com = self.angular_momentum_com(q, v)
        c = self.data.com[0]
        vc = self.data.vcom[0]
        rx, rz = c[0] - point_xz[0], c[2] - point_xz[1]
        return l_com + self.mass * (rz * vc[0] - rx * vc[2])

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic plus gravitational potential energy (J)."""
        kinetic = pin.computeKineticEnergy(self.model, self.data, q, v)
        potential = pin.computePotentialEnergy(self.model, self.data, q)
        return float(kinetic + potential)


def center_of_pressure(
    heel_x: np.ndarray | float, toe_x: np.ndarray | float, f_heel_z: np.ndarray | float, f_toe_z: np.ndarray | float,
    *, min_load: float = 1e-6,
) -> np.ndarray:
    """Centre of pressure (x) on flat ground from the two vertical contact forces; NaN where unloaded.

    Vectorised over samples. Applied to the contact points' z instead of x it gives the
    CoP height. The vertical forces are clipped at zero (a contact cannot pull), so a
    noisy negative force does not push the CoP outside the foot.
    """
    fh = np.maximum(np.asarray(f_heel_z, dtype=float), 0.0)  # np.maximum, not np.clip: cheaper per online sample
    ft = np.maximum(np.asarray(f_toe_z, dtype=float), 0.0)
    total = fh + ft
    moment = np.asarray(heel_x) * fh + np.asarray(toe_x) * ft
    return np.divide(moment, total, out=np.full(np.shape(total), np.nan), where=total > min_load)


# ------------------------------------------------------------- the foot's frame
# The foot's frame is the world's turned by the foot angle about +y. With c, s the cosine and sine
# of that angle (math.cos / math.sin on the per-sample paths, np.cos / np.sin on arrays), a vector
# (x, z) of the foot's frame has world components (c x + s z, -s x + c z); d/dangle of those is
# (z_world, -x_world). The same two expressions for every vector of the foot: its heel and toe
# offsets, the force sensors' readings (falldet.sim.blocks.sensors, falldet.learn.estimation).
def foot_to_world(x: np.ndarray | float, z: np.ndarray | float, c: np.ndarray | float, s: np.ndarray | float
                  ) -> tuple[np.ndarray | float, np.ndarray | float]:
    """World components of a foot-frame vector (x, z), the foot turned by an angle of cosine c and sine s."""
    return c * x + s * z, -s * x + c * z


def world_to_foot(x: np.ndarray | float, z: np.ndarray | float, c: np.ndarray | float, s: np.ndarray | float
                  ) -> tuple[np.ndarray | float, np.ndarray | float]:
    """Foot-frame components of a world vector (x, z): the inverse of :func:`foot_to_world`."""
    return c * x - s * z, s * x + c * z


def to_foot_frame(x: np.ndarray | float, z: np.ndarray | float, foot_angle: np.ndarray | float
                  ) -> tuple[np.ndarray | float, np.ndarray | float]:
    """A world-frame (x, z) vector in the foot's frame (rotation ``foot_angle`` about +y); vectorised."""
    return world_to_foot(x, z, np.cos(foot_angle), np.sin(foot_angle))


def to_world_frame(x: np.ndarray | float, z: np.ndarray | float, foot_angle: np.ndarray | float
                   ) -> tuple[np.ndarray | float, np.ndarray | float]:
    """The inverse of :func:`to_foot_frame`; vectorised."""
    return foot_to_world(x, z, np.cos(foot_angle), np.sin(foot_angle))




def standing_state(robot: Robot, q_ref: np.ndarray) -> np.ndarray:
    """q with the sole flat on z = 0 and the joints at the reference posture."""
    q = np.zeros(robot.model.nq)
    q[3:] = q_ref
    return q


__all__ = ["LWA", "Robot", "center_of_pressure", "foot_to_world", "to_foot_frame", "to_world_frame", "standing_state",
           "world_to_foot"]
