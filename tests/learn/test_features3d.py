"""The 3D features: Pinocchio on the URDF against MuJoCo's own CoM, CoM velocity and angular momentum on the same
robot mid-fall, and the polygon geometry against cases worked by hand."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from falldet.learn.features3d import signed_distance, state_features, support_polygon, trunk_tilt
from falldet.mujoco.humanoid.model import build_humanoid
from falldet.mujoco.humanoid.push import torso_body
from falldet.mujoco.humanoid.support import control, settled_state
from falldet.robots.reduce.humanoids import humanoid_spec, robots_dir


def test_signed_distance_and_nearest_edge_by_hand() -> None:
    square = support_polygon(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0]]))
    assert len(square) == 4  # the inner point is not a vertex
    assert signed_distance(np.array([0.5, 0.4]), square) == pytest.approx((-0.4, 270.0))  # nearest: the y = 0 edge
    assert signed_distance(np.array([2.0, 0.5]), square) == pytest.approx((1.0, 0.0))  # 1 m past the x = 1 edge
    distance, _ = signed_distance(np.array([2.0, 2.0]), square)
    assert distance == pytest.approx(math.sqrt(2.0))  # past a corner: the distance to the corner


def test_trunk_tilt_of_rotations_about_the_world_axes() -> None:
    assert trunk_tilt(pin.utils.rotate("x", 0.1)) == pytest.approx((0.1, 0.0))
    assert trunk_tilt(pin.utils.rotate("y", -0.2)) == pytest.approx((0.0, -0.2))


def mid_fall_state():
    """A G1 state 0.4 s after a 200 N push to its left-front (45 deg), from MuJoCo."""
    humanoid = build_humanoid("g1")
    model, data = humanoid.model, mujoco.MjData(humanoid.model)
    data.qpos[:] = settled_state(humanoid)
    body, force = torso_body(model), 200.0 * np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0])
    for step in range(round(1.4 / model.opt.timestep)):
        if step % 10 == 0:
            data.ctrl[:] = control(humanoid, data)
        pushing = 1.0 <= data.time < 1.075
        data.xfrc_applied[body, :3] = force if pushing else 0.0
        data.xfrc_applied[body, 3:] = np.cross(data.xipos[body] - data.xpos[body], force) if pushing else 0.0
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    return humanoid, data


def test_com_velocity_and_angular_momentum_agree_with_mujoco_mid_fall() -> None:
    """Pinocchio's CoM, CoM velocity and centroidal angular momentum of the URDF, at MuJoCo's state of the same
    robot mid-fall (its joints mapped by name, the free joint's twist turned into the base frame), against
    MuJoCo's subtree CoM, linear velocity and angular momentum about the CoM."""
    humanoid, data = mid_fall_state()
    model = pin.buildModelFromUrdf(str(robots_dir() / humanoid_spec("g1").urdf), pin.JointModelFreeFlyer())
    pdata = model.createData()
    q, v = pin.neutral(model), np.zeros(model.nv)
    q[:3], q[3:7] = data.qpos[:3], data.qpos[[4, 5, 6, 3]]  # quaternion (w, x, y, z) -> (x, y, z, w)
    rotation = data.xmat[1].reshape(3, 3)  # the root body's frame, where the free joint sits
    v[:3], v[3:6] = rotation.T @ data.qvel[:3], data.qvel[3:6]  # MuJoCo: world linear, body angular
    mj = humanoid.model
    for actuator in range(mj.nu):
        name = mj.joint(mj.actuator_trnid[actuator][0]).name
        joint = model.joints[model.getJointId(name)]
        q[joint.idx_q] = data.qpos[humanoid.qpos_index[actuator]]
        v[joint.idx_v] = data.qvel[humanoid.dof_index[actuator]]
    sole_corners = np.array([[0.0, 0.12, 0.0], [0.1, 0.12, 0.0], [0.1, -0.12, 0.0], [0.0, -0.12, 0.0]])
    features = state_features(model, pdata, q, v, sole_corners, model.getFrameId("torso_link"))
    np.testing.assert_allclose(pdata.com[0], data.subtree_com[0], atol=1e-6)
    np.testing.assert_allclose(pdata.vcom[0], data.subtree_linvel[0], atol=1e-6)
    assert abs(features["vcom_y"]) > 0.05  # it is moving: the comparison is not of a robot at rest
    l_mujoco = data.subtree_angmom[0]
    np.testing.assert_allclose([features["L_com_x"], features["L_com_y"], features["L_com_z"]], l_mujoco,
                               atol=1e-3 * max(1.0, np.abs(l_mujoco).max()))
