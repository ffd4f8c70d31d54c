"""Standing a humanoid: joint PD about the posture plus gravity and contact-support torques and the planar law's
ankle terms over both legs (:func:`ankle_torques`), torque limited.

The feed-forward torque is what holds the posture still with the weight on the feet:
``tau = (g(q) - J_c^T f)`` over the joints, where ``g`` is MuJoCo's bias force at rest (gravity), ``J_c``
the stacked 6-row Jacobians of the two sole plates and ``f`` the smallest pair of sole wrenches (least
squares) that balances the base's six rows, ``g_base = J_c,base^T f``: the weight and its moments carried by
the two feet. It is recomputed every ``support_period`` from the current state (not only at the posture),
so that the joints settle where the soles really rest. The PD is MuJoCo's own actuator
(:mod:`falldet.mujoco.humanoid.model`): ``ctrl = q_ref + tau / kp``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from falldet.mujoco.humanoid.model import HumanoidModel
from falldet.mujoco.model import require_mujoco


def ankle_torques(humanoid: HumanoidModel, data) -> np.ndarray:
    """The planar law's ankle terms over both legs, as joint torques on each foot (actuator order).

    Per leg, half of: the CoM-velocity damping, ``+d_com v_x`` at the ankle pitch and ``-d_com v_y`` at the ankle
    roll (a torque on the foot; its reaction turns the leg against the CoM's motion), and the foot-flat term
    ``-(k_foot tilt + d_foot tilt rate)`` about each axis (the foot's pitch and roll from level). The signs
    are the planar law's with the chain reversed: the planar ankle turns the shank on the foot, the URDF's
    turns the foot on the shank. ``data`` must hold the velocities (``mj_forward`` done).
    """
    mujoco = require_mujoco()
    g = humanoid.gains
    model = humanoid.model
    tau = np.zeros(model.nu)
    if not (g.d_com or g.k_foot or g.d_foot):
        return tau
    mujoco.mj_subtreeVel(model, data)
    v = data.subtree_linvel[0]
    for pitch, roll, sole in zip(humanoid.ankle_pitch, humanoid.ankle_roll, humanoid.soles, strict=True):
        rot = data.xmat[model.geom_bodyid[sole]].reshape(3, 3)
        omega = data.cvel[model.geom_bodyid[sole]][:3]
        tilt_pitch, tilt_roll = np.arctan2(-rot[2, 0], rot[2, 2]), np.arctan2(rot[2, 1], rot[2, 2])
        tau[pitch] += 0.5 * (g.d_com * v[0] - g.k_foot * tilt_pitch - g.d_foot * omega[1])
        tau[roll] += 0.5 * (-g.d_com * v[1] - g.k_foot * tilt_roll - g.d_foot * omega[0])
    return tau


def control(humanoid: HumanoidModel, data) -> np.ndarray:
    """``ctrl``: the posture plus the support and ankle torques folded into the PD target."""
    tau = support_torques(humanoid, data) + ankle_torques(humanoid, data)
    return humanoid.q_ref[humanoid.qpos_index] + tau / humanoid.model.actuator_gainprm[:, 0]


def support_torques(humanoid: HumanoidModel, data) -> np.ndarray:
    """The joints' gravity-and-support torques at ``data``'s state (module doc); ``data`` gets ``mj_forward``."""
    mujoco = require_mujoco()
    model = humanoid.model
    mujoco.mj_forward(model, data)
    bias = data.qfrc_bias.copy()
    rows = []
    for geom in humanoid.soles:
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jacGeom(model, data, jacp, jacr, geom)
        rows += [jacp, jacr]
    jac = np.vstack(rows)
    wrenches = np.linalg.lstsq(jac[:, :6].T, bias[:6], rcond=None)[0]
    return (bias - jac.T @ wrenches)[humanoid.dof_index]


@dataclass
class Standing:
    """The standing loop's result: the largest joint deviation from the posture (rad) over the run, the final
    one, the base height drift (m) and the summed vertical sole force over the weight at the end."""

    max_deviation: float
    final_deviation: float
    base_drift: float
    load_ratio: float


def settled_state(humanoid: HumanoidModel, seconds: float = 1.0, *, support_period: float = 0.02) -> np.ndarray:
    """``qpos`` at rest on the floor: the posture run ``seconds`` under the standing controller, so that the soft
    contact has sunk to carry the weight (about 1 mm); a trajectory starts there, at rest, as the planar
    simulator starts at its equilibrium."""
    mujoco = require_mujoco()
    data = mujoco.MjData(humanoid.model)
    data.qpos[:] = humanoid.q_ref
    run_standing(humanoid, data, seconds, support_period)
    return data.qpos.copy()


def step_controlled(humanoid: HumanoidModel, data, seconds: float, support_period: float = 0.02, *,
                    before_step: Callable[[object], None] | None = None,
                    after_step: Callable[[object], bool] | None = None) -> bool:
    """Step ``data`` for ``seconds`` under the standing controller (its control updated every ``support_period``),
    calling ``before_step(data)`` before each step (e.g. a push) and ``after_step(data)`` after it; True when
    ``after_step`` said stop, else False. The one control loop of the 3D humanoids."""
    mujoco = require_mujoco()
    model = humanoid.model
    every = max(1, round(support_period / model.opt.timestep))
    for step in range(round(seconds / model.opt.timestep)):
        if step % every == 0:
            data.ctrl[:] = control(humanoid, data)
        if before_step is not None:
            before_step(data)
        mujoco.mj_step(model, data)
        if after_step is not None and after_step(data):
            return True
    return False


def run_standing(humanoid: HumanoidModel, data, seconds: float, support_period: float) -> float:
    """Step ``data`` under the standing controller for ``seconds``; the largest joint deviation from the posture."""
    target = humanoid.q_ref[humanoid.qpos_index]
    worst = [0.0]

    def track(d) -> bool:
        worst[0] = max(worst[0], float(np.abs(d.qpos[humanoid.qpos_index] - target).max()))
        return False

    step_controlled(humanoid, data, seconds, support_period, after_step=track)
    return worst[0]


def stand(humanoid: HumanoidModel, seconds: float = 10.0, *, support_period: float = 0.02) -> Standing:
    """Run the standing controller undisturbed for ``seconds`` from the settled state (:func:`settled_state`)."""
    mujoco = require_mujoco()
    model = humanoid.model
    data = mujoco.MjData(model)
    data.qpos[:] = settled_state(humanoid, support_period=support_period)
    target = humanoid.q_ref[humanoid.qpos_index]
    worst = run_standing(humanoid, data, seconds, support_period)
    return Standing(worst, float(np.abs(data.qpos[humanoid.qpos_index] - target).max()),
                    float(data.qpos[2] - humanoid.q_ref[2]), sole_load(humanoid, data) / (humanoid.mass * 9.81))


def sole_load(humanoid: HumanoidModel, data) -> float:
    """The summed normal force (N) of the floor on the sole plates."""
    mujoco = require_mujoco()
    force = np.zeros(6)
    total = 0.0
    for i in range(data.ncon):
        contact = data.contact[i]
        if contact.geom1 in humanoid.soles or contact.geom2 in humanoid.soles:
            mujoco.mj_contactForce(humanoid.model, data, i, force)
            total += force[0]
    return total


__all__ = ["Standing", "ankle_torques", "control", "run_standing", "settled_state", "sole_load", "stand",
           "step_controlled", "support_torques"]
