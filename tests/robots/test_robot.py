"""The URDF against the documented anthropometric table, in Pinocchio and in yourdfpy."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from falldet.errors import URDFError
from falldet.robots.model import Robot, center_of_pressure
from falldet.robots.packaged import DEFAULT_URDF
from falldet.schema import Q_NAMES

H, M = 1.75, 75.0  # the body height and mass the URDF comment states
# Winter's table: (mass fraction, doubled for the two lumped legs; length fraction of H)
TABLE = {
    "foot": (2 * 0.0145, 0.152), "shank": (2 * 0.0465, 0.246), "thigh": (2 * 0.100, 0.245), "torso": (0.678, 0.470),
}


def test_pinocchio_masses_and_coordinates(robot: Robot) -> None:
    assert tuple(robot.model.names)[1:] == Q_NAMES
    for link, (fraction, _) in TABLE.items():
        body = robot.model.frames[robot.model.getFrameId(link)]
        inertia = robot.model.inertias[body.parentJoint]
        assert inertia.mass == pytest.approx(fraction * M, rel=1e-3), link
    assert robot.mass == pytest.approx(M, rel=1e-3)


def test_lengths_from_frames(robot: Robot) -> None:
    q = np.zeros(6)  # upright, sole on z = 0
    p = {n: robot.frame_xz(q, n) for n in ("heel", "toe", "ankle", "knee", "hip", "head")}
    assert np.linalg.norm(p["toe"] - p["heel"]) == pytest.approx(TABLE["foot"][1] * H, rel=1e-3)
    assert np.linalg.norm(p["knee"] - p["ankle"]) == pytest.approx(TABLE["shank"][1] * H, rel=1e-3)
    assert np.linalg.norm(p["hip"] - p["knee"]) == pytest.approx(TABLE["thigh"][1] * H, rel=1e-3)
    assert np.linalg.norm(p["head"] - p["hip"]) == pytest.approx(TABLE["torso"][1] * H, rel=1e-3)
    assert p["head"][1] == pytest.approx(H, rel=1e-3)  # standing upright, the head top is at body height
    assert p["heel"][1] == pytest.approx(0.0) and p["toe"][1] == pytest.approx(0.0)


def test_yourdfpy_agrees(robot: Robot) -> None:
    urdf = yourdfpy.URDF.load(str(DEFAULT_URDF), load_meshes=False)
    assert tuple(urdf.actuated_joint_names) == Q_NAMES
    for link, (fraction, _) in TABLE.items():
        assert urdf.link_map[link].inertial.mass == pytest.approx(fraction * M, rel=1e-3)
    urdf.update_cfg(np.zeros(6))
    head = urdf.get_transform("head", "world")[:3, 3]
    assert head[2] == pytest.approx(robot.frame_xz(np.zeros(6), "head")[1])
    for link in TABLE:
        assert urdf.link_map[link].visuals and urdf.link_map[link].collisions


def test_angular_momentum_about_point_matches_sum_over_bodies(robot: Robot) -> None:
    """L about a point from the centroidal momentum equals the sum of m (r - p) x v + I w over links."""
    rng = np.random.default_rng(0)
    q, v = rng.normal(size=6) * 0.3, rng.normal(size=6)
    point = np.array([0.1, -0.02])
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q, v)
    total = 0.0
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        if inertia.mass == 0:
            continue
        oMi = data.oMi[j]
        com_world = oMi.act(inertia.lever)
        vel = data.v[j]  # spatial velocity in the joint frame
        v_com = oMi.rotation @ (vel.linear + np.cross(vel.angular, inertia.lever))
        w = oMi.rotation @ vel.angular
        r = com_world[[0, 2]] - point
        total += inertia.mass * (r[1] * v_com[0] - r[0] * v_com[2])
        total += (oMi.rotation @ inertia.inertia @ oMi.rotation.T @ w)[1]
    assert robot.angular_momentum_about(q, v, point) == pytest.approx(total, rel=1e-9, abs=1e-9)


def test_center_of_pressure() -> None:
    assert center_of_pressure(-0.05, 0.216, 300.0, 100.0) == pytest.approx((-0.05 * 300 + 0.216 * 100) / 400)
    assert np.isnan(center_of_pressure(-0.05, 0.216, 0.0, 0.0))


def test_bad_urdf_errors(tmp_path) -> None:
    with pytest.raises(URDFError, match="not found"):
        Robot.from_urdf(tmp_path / "missing.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")  # truncated XML
    with pytest.raises(URDFError, match="cannot parse"):
        Robot.from_urdf(broken)
    other = tmp_path / "arm.urdf"
    other.write_text("<robot name='arm'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
                     "<parent link='a'/><child link='b'/><axis xyz='0 1 0'/><limit effort='1' velocity='1'/>"
                     "</joint></robot>")
    with pytest.raises(URDFError, match="must have joints"):
        Robot.from_urdf(other)
