"""The MJCF model of a falldet robot, built with ``mujoco.MjSpec`` from its Pinocchio model.

Not MuJoCo's own URDF import: the bodies, joints and inertias are taken from the Pinocchio
model that falldet simulates (so a varied robot, ``Robot.varied``, transfers too), and the
planar base is one body with three joints (slide x, slide z, hinge y, in that order, as
``q = [foot_x, foot_z, foot_angle, ...]``), with no massless intermediate bodies. Each link
keeps its mass and CoM; its rotational inertia is the Pinocchio inertia about the pitch
axis (``I_yy`` about the CoM), made isotropic: only ``I_yy`` enters a planar motion, and an
isotropic tensor always meets MuJoCo's triangle inequality. Heel and toe are small spheres
whose lowest point is the URDF's heel / toe frame when the sole is flat; a plane is the
ground; they are the only colliding geoms. Joint limits are the URDF's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from falldet.checks import check_all
from falldet.errors import ConfigError, URDFError
from falldet.mujoco.config import MujocoConfig
from falldet.robots.model import Robot
from falldet.schema import FIRST_ACTUATED, JOINT_NAMES, Q_NAMES

#: The sites the loop reads: contact points, the push point, the fall check's points.
SITES: tuple[str, ...] = ("heel", "toe", "push", "ankle", "knee", "hip", "head")
#: The MuJoCo body of each Pinocchio joint with a body (the base's three joints share the foot's).
BODY_NAMES: tuple[str, ...] = ("foot", *(f"link_{name}" for name in JOINT_NAMES))


def require_mujoco():
    """The ``mujoco`` module, or a ConfigError saying how to install it."""
    try:
        import mujoco
    except ImportError as exc:
        raise ConfigError(f"the MuJoCo source needs MuJoCo: pip install 'falldet[mujoco]' ({exc})") from None
    return mujoco


@dataclass(frozen=True)
class MujocoModel:
    """A compiled model and the ids the control loop uses."""

    model: object  # mujoco.MjModel
    site_ids: dict[str, int]
    geom_ids: dict[str, int]  # heel, toe, floor
    torso_body: int


def _check_base(robot: Robot) -> None:
    model = robot.model
    if model.nq != len(Q_NAMES) or model.nv != len(Q_NAMES):
        raise URDFError(f"{robot.urdf_path}: the MuJoCo source needs the planar 6-coordinate model, got nq={model.nq}")
    for joint in range(1, FIRST_ACTUATED + 1):
        if not model.jointPlacements[joint].isIdentity() or (joint < FIRST_ACTUATED and model.inertias[joint].mass):
            raise URDFError(f"{robot.urdf_path}: the planar base's joint '{model.names[joint]}' must sit at the "
                            "world origin and its first two links be massless (one MuJoCo body carries all three)")


def _add_inertial(body, inertia: pin.Inertia) -> None:
    body.explicitinertial = True
    body.mass = float(inertia.mass)
    body.ipos = np.asarray(inertia.lever, dtype=float)
    body.inertia = np.full(3, float(inertia.inertia[1, 1]))  # I_yy about the CoM, isotropic (module docstring)


def _add_site(spec_body, name: str, placement: pin.SE3) -> None:
    spec_body.add_site(name=name, pos=np.asarray(placement.translation, dtype=float), size=[0.005, 0, 0])


def build_spec(robot: Robot, friction: float, cfg: MujocoConfig):
    """The ``mujoco.MjSpec`` of ``robot`` standing on a plane of Coulomb friction ``friction``."""
    mujoco = require_mujoco()
    check_all(cfg)
    _check_base(robot)
    model = robot.model
    spec = mujoco.MjSpec()
    spec.modelname = model.name or "falldet"
    spec.compiler.degree = False  # joint ranges in rad, as the URDF's
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = cfg.timestep
    spec.option.gravity = [0.0, 0.0, -robot.gravity]
    spec.option.integrator = {"euler": mujoco.mjtIntegrator.mjINT_EULER,
                              "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}[str(cfg.integrator)]
    spec.option.cone = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC,
                        "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}[str(cfg.cone)]
    spec.option.impratio = cfg.impratio
    contact = {"contype": 1, "conaffinity": 1, "condim": 3, "friction": [friction, 0.0, 0.0],
               "solref": list(cfg.solref), "solimp": list(cfg.solimp)}
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], **contact)
    bodies = {}
    foot = spec.worldbody.add_body(name=BODY_NAMES[0])
    for joint, (kind, axis) in enumerate(((mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]),
                                          (mujoco.mjtJoint.mjJNT_SLIDE, [0, 0, 1]),
                                          (mujoco.mjtJoint.mjJNT_HINGE, [0, 1, 0])), start=1):
        foot.add_joint(name=model.names[joint], type=kind, axis=axis)
    _add_inertial(foot, model.inertias[FIRST_ACTUATED])
    bodies[FIRST_ACTUATED] = foot
    parent = foot
    for joint in range(FIRST_ACTUATED + 1, model.njoints):
        placement = model.jointPlacements[joint]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.asarray(placement.rotation, dtype=float).ravel())
        body = parent.add_body(name=BODY_NAMES[joint - FIRST_ACTUATED], pos=np.asarray(placement.translation),
                               quat=quat)
        body.add_joint(name=model.names[joint], type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], limited=True,
                       range=[model.lowerPositionLimit[joint - 1], model.upperPositionLimit[joint - 1]],
                       solref_limit=list(cfg.solref_limit))
        _add_inertial(body, model.inertias[joint])
        spec.add_actuator(name=model.names[joint], target=model.names[joint],
                          trntype=mujoco.mjtTrn.mjTRN_JOINT, gainprm=[1.0] + [0.0] * 9)
        bodies[joint] = parent = body
    for name in SITES:
        frame = model.frames[robot.frame_ids[name]]
        if frame.parentJoint not in bodies:
            raise URDFError(f"{robot.urdf_path}: frame '{name}' is not on a link of the planar model")
        _add_site(bodies[frame.parentJoint], name, frame.placement)
    r = cfg.contact_radius
    for name in ("heel", "toe"):
        frame = model.frames[robot.frame_ids[name]]
        if frame.parentJoint != FIRST_ACTUATED:
            raise URDFError(f"{robot.urdf_path}: contact frame '{name}' is not on the foot")
        foot.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0],
                      pos=np.asarray(frame.placement.translation) + [0.0, 0.0, r], **contact)
    return spec


def compile_model(robot: Robot, friction: float, cfg: MujocoConfig) -> MujocoModel:
    """The compiled model of :func:`build_spec` and its ids."""
    mujoco = require_mujoco()
    model = build_spec(robot, friction, cfg).compile()
    sites = {name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name) for name in SITES}
    geoms = {name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name) for name in ("heel", "toe", "floor")}
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, BODY_NAMES[-1])
    return MujocoModel(model, sites, geoms, torso)


__all__ = ["BODY_NAMES", "SITES", "MujocoModel", "build_spec", "compile_model", "require_mujoco"]
