"""A whole 3D humanoid of example-robot-data in MuJoCo, built with ``mujoco.MjSpec`` from its URDF.

The URDF is read by MuJoCo's own parser (its mesh paths made absolute: nothing is downloaded); the
root link gets a free joint; the collision geometry is the URDF's, but each foot's is replaced by one
plate 1 cm thick, the bottom of the bounding box of the foot's collision geoms in the foot's frame (the G1's
four sole spheres, the Talos's ankle mesh), so that the sole is flat and its edges are where the foot's
geometry ends; the other links between the ankle pitch joint and the foot collide with nothing. The
floor is a plane; the robot's geoms touch the floor but not each other (``contype`` / ``conaffinity``:
a fall is the first floor contact of a geom other than the soles'). Every joint gets a PD actuator
(MuJoCo's affine bias, so the damping is integrated implicitly with ``implicitfast``) whose force is
limited to the URDF's effort, the legs' gains half the planar law's each (:class:`HumanoidGains`); the
control is a target angle plus a feed-forward torque folded into it (:mod:`falldet.mujoco.humanoid.support`).
The standing posture is the SRDF's ``half_sitting`` where the robot ships one (:data:`SRDF_POSTURES`), else the
humanoid spec's documented keyframe (:mod:`falldet.robots.reduce.humanoids`), every other joint at 0, the base
lowered until the soles rest on the floor.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from xml.etree import ElementTree

import numpy as np

from falldet.errors import URDFError
from falldet.mujoco.model import require_mujoco
from falldet.robots.reduce.humanoids import HumanoidSpec, humanoid_spec, robots_dir

#: Contact bits: robot geoms collide with the floor only (a floor contact of a non-sole geom is a fall).
ROBOT_BITS, FLOOR_BITS = 2, 1
#: The whole-body standing posture where the robot ships an SRDF: its ``half_sitting`` (every joint, arms too);
#: elsewhere the humanoid spec's posture (the G1: Unitree's default standing keyframe, arms at 0).
SRDF_POSTURES: dict[str, str] = {"talos": "talos_data/srdf/talos.srdf"}


@dataclass(frozen=True)
class HumanoidGains:
    """The joint PD gains and the ankle law's gains.

    ``pitch_kp`` / ``pitch_kd`` (ankle, knee, hip: N m/rad, N m s/rad) and ``d_com`` (N s/m), ``k_foot``
    (N m/rad), ``d_foot`` (N m s/rad) are the planar law's, for both legs together: each leg's pitch joints
    (and its ankle roll joint, with the ankle's) get half. They come from the robot's planar file
    (``conf/robot/NAME.yaml``: biped4's tuned gains carried over by dynamic similarity, ``robots/gains.py``),
    by :meth:`planar`. Every other joint (hip roll and yaw, waist, arms, head) is held with ``kp_other``
    (legs, waist) or ``kp_upper``, ``kd = kp * damping_time``: stiff enough to stand, no planar counterpart.
    """

    pitch_kp: tuple[float, float, float] = (400.0, 400.0, 400.0)
    pitch_kd: tuple[float, float, float] = (20.0, 20.0, 20.0)
    d_com: float = 0.0
    k_foot: float = 0.0
    d_foot: float = 0.0
    kp_other: float = 200.0
    kp_upper: float = 40.0
    damping_time: float = 0.05  # s

    @classmethod
    def planar(cls, name: str) -> HumanoidGains:
        """The gains of the robot's planar file ``conf/robot/NAME.yaml`` (module doc of this class)."""
        from omegaconf import OmegaConf

        from falldet import CONF_DIR

        path = CONF_DIR / "robot" / f"{name}.yaml"
        if not path.is_file():
            raise URDFError(f"robot '{name}' has no planar robot file {path} to take its gains from")
        c = OmegaConf.load(path).controller
        return cls(tuple(float(k) for k in c.kp), tuple(float(k) for k in c.kd), float(c.d_com),
                   float(c.k_foot), float(c.d_foot))


@dataclass(frozen=True)
class HumanoidModel:
    """A compiled humanoid: the model, its standing ``q_ref``, the sole geoms (left, right), the actuated joints'
    qpos and dof addresses in actuator order, and the robot's total mass."""

    name: str
    model: object  # mujoco.MjModel
    q_ref: np.ndarray
    soles: tuple[int, int]
    qpos_index: np.ndarray
    dof_index: np.ndarray
    mass: float
    gains: HumanoidGains
    ankle_pitch: tuple[int, int]  # actuator indices (left, right)
    ankle_roll: tuple[int, int]


def _urdf_text(spec: HumanoidSpec) -> str:
    root = robots_dir()
    path = root / spec.urdf
    if not path.is_file():
        raise URDFError(f"{path}: no such URDF in example-robot-data (robot '{spec.name}')")
    text = re.sub(r"package:/+example-robot-data/robots/", f"{root.as_posix()}/", path.read_text(encoding="utf-8"))
    compiler = '<mujoco><compiler balanceinertia="true" discardvisual="true" fusestatic="false"/></mujoco>'
    return re.sub(r"(<robot[^>]*>)", lambda m: m.group(1) + compiler, text, count=1)


def _foot_bodies(model, spec: HumanoidSpec) -> tuple[int, int]:
    """The deepest body below each ankle pitch joint that holds collision geometry (the foot)."""
    feet = []
    for joint in spec.ankle:
        jid = model.joint(joint).id
        start = int(model.jnt_bodyid[jid])
        below = [b for b in range(model.nbody) if _descends(model, b, start) and model.body_geomnum[b] > 0]
        if not below:
            raise URDFError(f"robot '{spec.name}': no collision geometry at or below the joint '{joint}' (a foot)")
        feet.append(max(below, key=lambda b: _depth(model, b)))
    return feet[0], feet[1]


def _descends(model, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return False


def _depth(model, body: int) -> int:
    depth = 0
    while body > 0:
        body, depth = int(model.body_parentid[body]), depth + 1
    return depth


#: m: the thickness of a sole plate
SOLE_THICKNESS = 0.01


def _sole_box(model, body: int) -> tuple[np.ndarray, np.ndarray]:
    """(centre, half sizes) in the body's frame of the sole plate: the horizontal extent of the body's collision
    geoms (a mesh's vertices, a primitive's bounding box), :data:`SOLE_THICKNESS` thick at its bottom."""
    lows, highs = [], []
    mujoco = require_mujoco()
    for g in range(model.body_geomadr[body], model.body_geomadr[body] + model.body_geomnum[body]):
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:  # its vertices: a mesh's own frame is its principal
            mesh = model.geom_dataid[g]  # axes, where the corners of its box would overreach turned into the body's
            points = model.mesh_vert[model.mesh_vertadr[mesh]: model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]]
        else:
            centre, half = model.geom_aabb[g][:3], model.geom_aabb[g][3:]
            points = _box_corners(half) + centre
        points = points @ _quat_matrix(model.geom_quat[g]).T + model.geom_pos[g]
        lows.append(points.min(axis=0))
        highs.append(points.max(axis=0))
    low, high = np.min(lows, axis=0), np.max(highs, axis=0)
    high[2] = low[2] + SOLE_THICKNESS
    return 0.5 * (low + high), 0.5 * (high - low)


def _box_corners(half: np.ndarray) -> np.ndarray:
    """The 8 corners (8, 3) of a box of half sizes ``half`` about its centre, in its own frame."""
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half


def _quat_matrix(quat: np.ndarray) -> np.ndarray:
    mujoco = require_mujoco()
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out.reshape(3, 3)


def leg_joints(model, spec: HumanoidSpec, feet: tuple[int, int]) -> dict[str, tuple[str, str]]:
    """(left, right) joint names of the ankle, knee, hip pitch and the ankle roll (the joint of each foot body)."""
    roll = tuple(model.joint(next(j for j in range(model.njnt) if model.jnt_bodyid[j] == f)).name for f in feet)
    return {"ankle": spec.ankle, "knee": spec.knee, "hip": spec.hip, "roll": roll}


def _add_actuators(spec, model, gains: HumanoidGains, legs: dict[str, tuple[str, str]]) -> None:
    """A PD actuator per joint (target angle in ``ctrl``), its force limited to the URDF's effort; the leg joints'
    gains half the planar law's each (:class:`HumanoidGains`)."""
    mujoco = require_mujoco()
    per_leg = {name: (gains.pitch_kp[i] / 2, gains.pitch_kd[i] / 2)
               for kind, i in (("ankle", 0), ("knee", 1), ("hip", 2), ("roll", 0)) for name in legs[kind]}
    for j in range(1, model.njnt):
        name = model.joint(j).name
        if name in per_leg:
            kp, kd = per_leg[name]
        else:
            lower = any(part in name for part in ("hip", "knee", "ankle", "waist", "torso", "leg"))
            kp = gains.kp_other if lower else gains.kp_upper
            kd = kp * gains.damping_time
        actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        actuator.gainprm[0] = kp
        actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        actuator.biasprm[1], actuator.biasprm[2] = -kp, -kd
        if model.jnt_actfrclimited[j]:
            actuator.forcelimited = True
            actuator.forcerange = list(model.jnt_actfrcrange[j])


def build_humanoid(name: str, gains: HumanoidGains | None = None, *, timestep: float = 0.002) -> HumanoidModel:
    """The humanoid ``name`` (``robots.reduce.humanoids.HUMANOIDS``) standing on a floor, actuated (module doc)."""
    mujoco = require_mujoco()
    spec_robot = humanoid_spec(name)
    spec = mujoco.MjSpec.from_string(_urdf_text(spec_robot))
    spec.worldbody.first_body().add_freejoint(name="root")
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    draft = spec.compile()  # to read the joints, the feet and their geometry's bounding boxes
    feet = _foot_bodies(draft, spec_robot)
    boxes = {draft.body(b).name: _sole_box(draft, b) for b in feet}
    ankles = [int(draft.jnt_bodyid[draft.joint(j).id]) for j in spec_robot.ankle]
    foot_chain = {draft.body(b).name for b in range(draft.nbody) if any(_descends(draft, b, a) for a in ankles)}
    for body in spec.bodies:
        for geom in list(body.geoms):
            if body.name in boxes:
                spec.delete(geom)
            elif body.name in foot_chain:  # the ankle's other links: inside the foot, never the floor's
                geom.contype, geom.conaffinity = 0, 0
            else:
                geom.contype, geom.conaffinity = ROBOT_BITS, 0
    for foot, (centre, half) in boxes.items():
        spec.body(foot).add_geom(name=f"{foot}_sole", type=mujoco.mjtGeom.mjGEOM_BOX, pos=centre, size=half,
                                 contype=ROBOT_BITS, conaffinity=0, friction=[1.0, 0.005, 0.0001])
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], contype=FLOOR_BITS,
                            conaffinity=ROBOT_BITS)
    gains = gains if gains is not None else HumanoidGains.planar(name)
    legs = leg_joints(draft, spec_robot, feet)
    _add_actuators(spec, draft, gains, legs)
    model = spec.compile()
    soles = (model.geom(f"{draft.body(feet[0]).name}_sole").id, model.geom(f"{draft.body(feet[1]).name}_sole").id)
    joints = [model.actuator_trnid[a][0] for a in range(model.nu)]
    q_ref = standing_posture(model, spec_robot, soles)
    actuator_of = {model.joint(j).name: a for a, j in enumerate(joints)}
    return HumanoidModel(name, model, q_ref, soles, np.array([model.jnt_qposadr[j] for j in joints]),
                         np.array([model.jnt_dofadr[j] for j in joints]), float(mujoco.mj_getTotalmass(model)),
                         gains, tuple(actuator_of[j] for j in legs["ankle"]),
                         tuple(actuator_of[j] for j in legs["roll"]))


def posture_angles(spec: HumanoidSpec) -> dict[str, float]:
    """Joint name -> angle (rad) of the standing posture: the SRDF's ``half_sitting`` (:data:`SRDF_POSTURES`), or
    the spec's."""
    if spec.name not in SRDF_POSTURES:
        return dict(spec.posture)
    path = robots_dir() / SRDF_POSTURES[spec.name]
    state = ElementTree.parse(path).getroot().find("group_state[@name='half_sitting']")
    if state is None:
        raise URDFError(f"{path}: no group_state 'half_sitting'")
    return {j.get("name"): float(j.get("value")) for j in state.findall("joint") if " " not in j.get("value").strip()}


def standing_posture(model, spec: HumanoidSpec, soles: tuple[int, int]) -> np.ndarray:
    """``qpos`` of the standing posture (other joints 0), checked against the joint limits, the soles on the floor."""
    mujoco = require_mujoco()
    q = np.zeros(model.nq)
    q[3] = 1.0
    angles = posture_angles(spec)
    for j in range(1, model.njnt):
        name = model.joint(j).name
        angle = float(angles.get(name, 0.0))
        low, high = model.jnt_range[j]
        if model.jnt_limited[j] and not low - 1e-9 <= angle <= high + 1e-9:
            raise URDFError(f"robot '{spec.name}': the standing posture puts '{name}' at {angle} rad, outside its "
                            f"limits [{low:g}, {high:g}]")
        q[model.jnt_qposadr[j]] = angle
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    lowest = min(_lowest_corner(model, data, g) for g in soles)
    q[2] -= lowest
    return q


def _lowest_corner(model, data, geom: int) -> float:
    corners = _box_corners(model.geom_size[geom])
    return float((corners @ data.geom_xmat[geom].reshape(3, 3).T + data.geom_xpos[geom])[:, 2].min())


__all__ = ["FLOOR_BITS", "ROBOT_BITS", "HumanoidGains", "HumanoidModel", "build_humanoid", "standing_posture"]
