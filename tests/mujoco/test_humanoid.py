"""The whole 3D humanoids in MuJoCo: the model against Pinocchio on the same URDF, standing, bad postures."""

from __future__ import annotations

import re

import mujoco  # in the test extra: a missing MuJoCo fails these tests rather than skipping them
import numpy as np
import pinocchio as pin
import pytest

import falldet.mujoco.humanoid.model as humanoid_model
from falldet.errors import ConfigError, URDFError
from falldet.mujoco.humanoid.model import build_humanoid
from falldet.mujoco.humanoid.push import Push, fall_threshold, simulate_push
from falldet.mujoco.humanoid.support import settled_state, sole_load, stand, support_torques
from falldet.robots.reduce.humanoids import humanoid_spec, robots_dir

ROBOTS = ("g1", "talos")


@pytest.fixture(scope="module", params=ROBOTS)
def humanoid(request):
    return build_humanoid(request.param)


def test_mass_and_joints_are_pinocchios_of_the_same_urdf(humanoid) -> None:
    """MuJoCo's model of the URDF against Pinocchio's free-flyer model of it: the total mass, the joints and, at
    the standing posture, the CoM relative to the base (the feet's sole plates are geometry, no mass)."""
    path = robots_dir() / humanoid_spec(humanoid.name).urdf
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    assert humanoid.mass == pytest.approx(sum(i.mass for i in model.inertias), rel=1e-9)
    names = [humanoid.model.joint(humanoid.model.actuator_trnid[a][0]).name for a in range(humanoid.model.nu)]
    assert sorted(names) == sorted(n for n in model.names[2:])  # every actuated joint, each once
    q = pin.neutral(model)
    q[:7] = humanoid.q_ref[[0, 1, 2, 4, 5, 6, 3]]  # MuJoCo's (w, x, y, z) against Pinocchio's (x, y, z, w)
    for name, address in zip(names, humanoid.qpos_index, strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = humanoid.q_ref[address]
    com = pin.centerOfMass(model, model.createData(), q)
    data = mujoco.MjData(humanoid.model)
    data.qpos[:] = humanoid.q_ref
    mujoco.mj_forward(humanoid.model, data)
    np.testing.assert_allclose(data.subtree_com[0], com, atol=1e-6)


@pytest.mark.parametrize("name", ROBOTS)
def test_stands_ten_seconds_within_2e_3_rad(name) -> None:
    """Undisturbed from rest on the floor: every joint within 2e-3 rad of the posture for 10 s, the base within
    2 mm, and the floor's normal force on the soles the robot's weight (static equilibrium)."""
    result = stand(build_humanoid(name), 10.0)
    assert result.max_deviation < 2e-3, result
    assert abs(result.base_drift) < 2e-3, result
    assert result.load_ratio == pytest.approx(1.0, abs=1e-3), result


def test_the_support_torques_make_the_settled_state_a_static_equilibrium(humanoid) -> None:
    """At rest on the floor, the PD target plus the gravity-and-support feed-forward leaves (almost) no
    acceleration in any coordinate (the floor's contact forces do the rest); without the feed-forward the joints
    accelerate at tens of rad/s^2: the torques are what holds the robot, not the PD's stiffness."""
    model, data = humanoid.model, mujoco.MjData(humanoid.model)
    data.qpos[:] = settled_state(humanoid)
    target = humanoid.q_ref[humanoid.qpos_index]
    data.ctrl[:] = target + support_torques(humanoid, data) / model.actuator_gainprm[:, 0]
    mujoco.mj_forward(model, data)
    assert np.abs(data.qacc[:6]).max() < 0.05 and np.abs(data.qacc[6:]).max() < 1.0  # measured 0.01 / 0.35
    assert sole_load(humanoid, data) == pytest.approx(humanoid.mass * 9.81, rel=0.01)
    data.ctrl[:] = target
    mujoco.mj_forward(model, data)
    assert np.abs(data.qacc[6:]).max() > 20.0  # measured 72-78


def test_sole_plates_span_the_feet(humanoid) -> None:
    """One flat plate per foot, its bottom on the floor at the posture, as long as the foot's collision geometry."""
    half = humanoid.model.geom_size[list(humanoid.soles)]
    np.testing.assert_allclose(half[0], half[1])  # left and right alike
    assert 0.08 < half[0][0] < 0.2 and 0.02 < half[0][1] < 0.1 and half[0][2] == pytest.approx(0.005)


def test_sole_plates_are_the_feet_meshes_extent_in_pinocchio(humanoid) -> None:
    """Each plate's x and y extent and its bottom are those of the foot's collision geometry read by Pinocchio
    (hpp-fcl's mesh vertices, spheres' centres and radii) in the foot link's frame: an independent reading of the
    same URDF; the Talos's heel and toe are the planar reduction's too (docs/robots.md)."""
    from falldet.robots.reduce.humanoids import object_extent

    spec = humanoid_spec(humanoid.name)
    path = robots_dir() / spec.urdf
    model, collision, _ = pin.buildModelsFromUrdf(str(path), str(robots_dir().parent.parent), pin.JointModelFreeFlyer())
    m = humanoid.model
    for geom in humanoid.soles:
        frame = model.frames[model.getFrameId(m.body(int(m.geom_bodyid[geom])).name)]  # the foot link
        to_link = frame.placement.inverse()  # from its joint's frame, where the geometry is placed
        objects = [o for o in collision.geometryObjects if o.parentJoint == frame.parentJoint]
        extent = np.array([object_extent(o, to_link * o.placement, axis) for o in objects
                           for axis in range(3)]).reshape(len(objects), 3, 2)
        low, high = extent[:, :, 0].min(axis=0), extent[:, :, 1].max(axis=0)
        centre, half = m.geom_pos[geom], m.geom_size[geom]
        np.testing.assert_allclose(centre[:2] - half[:2], low[:2], atol=1e-6)
        np.testing.assert_allclose(centre[:2] + half[:2], high[:2], atol=1e-6)
        assert centre[2] - half[2] == pytest.approx(low[2], abs=1e-6)
    if humanoid.name == "talos":
        from falldet.robots.model import Robot
        from falldet.robots.packaged import packaged_urdf

        heel, toe = Robot.from_urdf(packaged_urdf("talos")).foot_points()
        plate = m.geom_pos[humanoid.soles[0]][0] + np.array([-1.0, 1.0]) * m.geom_size[humanoid.soles[0]][0]
        np.testing.assert_allclose(plate, [heel[0], toe[0]], atol=1e-4)  # the ankle above x = 0 in both


def test_a_posture_outside_the_joint_limits_is_one_line(monkeypatch) -> None:
    """Without its SRDF, Talos's spec posture (legs only) leaves the arms at 0, outside arm_left_2_joint's limits."""
    monkeypatch.setattr(humanoid_model, "SRDF_POSTURES", {})
    with pytest.raises(URDFError, match=r"robot 'talos': the standing posture puts 'arm_left_2_joint' at 0.0 rad, "
                                        r"outside its limits \[0.00872665, 2.87107\]"):
        build_humanoid("talos")


def test_a_foot_without_collision_geometry_is_one_line(monkeypatch, capsys, tmp_path) -> None:
    """The G1's left foot links stripped of their collision geometry: no sole to stand on, one line and exit 2."""
    from helpers.cli import run_main

    original = humanoid_model._urdf_text

    def without_left_foot(spec):
        text = original(spec)
        for link in ("left_ankle_pitch_link", "left_ankle_roll_link"):
            text = re.sub(rf'(<link name="{link}">.*?</link>)',
                          lambda m: re.sub(r"<collision>.*?</collision>", "", m.group(1), flags=re.S), text,
                          flags=re.S)
        return text

    monkeypatch.setattr(humanoid_model, "_urdf_text", without_left_foot)
    with pytest.raises(URDFError, match="robot 'g1': no collision geometry at or below the joint "
                                        "'left_ankle_pitch_joint' \\(a foot\\)"):
        build_humanoid("g1")
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=push3d", f"hydra.run.dir={tmp_path / 'r'}")
    assert status == 2 and err.strip().splitlines() == [
        "error: robot 'g1': no collision geometry at or below the joint 'left_ankle_pitch_joint' (a foot)"]


# ----------------------------------------------------------------------------- pushes from any direction
@pytest.mark.parametrize("azimuth", [0.0, 90.0, 180.0, 270.0])
def test_a_strong_push_falls_toward_its_side_and_none_stands(humanoid, azimuth) -> None:
    """Pushed hard (400 N for 0.075 s at the torso's CoM) the robot falls, a non-sole geom on the floor, toward
    the push's side; unpushed it stands the same 6 s."""
    fell = simulate_push(humanoid, Push(400.0, azimuth))
    assert fell.fell and 1.0 < fell.t_fall < 6.0 and fell.geom
    assert abs((fell.fall_azimuth - azimuth + 180.0) % 360.0 - 180.0) < 30.0, fell
    assert not simulate_push(humanoid, Push(0.0, azimuth)).fell


def test_left_and_right_thresholds_mirror_each_other() -> None:
    """The G1 is left-right symmetric: under the joint PD and support torques its abrupt fall thresholds at 90 and
    270 degrees agree to the bisection's tolerance, and a diagonal lies between the sagittal and the lateral one.
    (With the ankle law they differ by 4-7 N, docs/robots3d.md: an open question.)"""
    from falldet.mujoco.humanoid.model import HumanoidGains

    gains = build_humanoid("g1").gains
    g1 = build_humanoid("g1", HumanoidGains(gains.pitch_kp, gains.pitch_kd))
    left, right = fall_threshold(g1, 90.0, tolerance=2.0), fall_threshold(g1, 270.0, tolerance=2.0)
    assert abs(left[1] - right[1]) <= 2.0 and left[0] < left[1]
    forward, diagonal = fall_threshold(g1, 0.0, tolerance=2.0), fall_threshold(g1, 45.0, tolerance=2.0)
    assert forward[1] < diagonal[1] < left[1]


@pytest.mark.parametrize("kwargs,message", [
    ({"magnitude": 100.0, "kind": "sideways"}, "push kind must be one of ['abrupt', 'incipient'], got 'sideways'"),
    ({"magnitude": -5.0}, "push magnitude must be a finite number >= 0 N, got -5.0"),
    ({"magnitude": 5.0, "azimuth": float("nan")}, "push azimuth must be a finite number of degrees, got nan"),
])
def test_a_bad_push_is_one_line(kwargs, message) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        Push(**kwargs)


def test_leg_gains_are_half_the_planar_files_and_the_ankle_law_holds_a_push() -> None:
    """Each leg's pitch joints get half of the planar robot file's gains (the law is for both legs together), and
    the planar ankle law (CoM damping, foot flat) keeps the G1 up under a forward push that the same PD without it
    cannot hold."""
    from omegaconf import OmegaConf

    from falldet import CONF_DIR
    from falldet.mujoco.humanoid.model import HumanoidGains

    planar = OmegaConf.load(CONF_DIR / "robot" / "g1.yaml").controller
    g1 = build_humanoid("g1")
    names = [g1.model.joint(g1.model.actuator_trnid[a][0]).name for a in range(g1.model.nu)]
    kp = dict(zip(names, g1.model.actuator_gainprm[:, 0], strict=True))
    for joint, planar_kp in zip(("left_ankle_pitch_joint", "right_knee_joint", "left_hip_pitch_joint"), planar.kp,
                                strict=True):
        assert kp[joint] == pytest.approx(planar_kp / 2)
    assert kp["left_ankle_roll_joint"] == pytest.approx(planar.kp[0] / 2)
    push = Push(60.0, 0.0)
    assert not simulate_push(g1, push).fell
    g = g1.gains
    without = build_humanoid("g1", HumanoidGains(g.pitch_kp, g.pitch_kd))  # the same PD, no ankle law
    assert simulate_push(without, push).fell


# ----------------------------------------------------------------------------- the jobs
def test_push3d_and_calibrate3d_from_the_command_line(monkeypatch, capsys, tmp_path) -> None:
    """``+experiment=push3d`` prints a push's outcome, ``+experiment=calibrate3d`` writes the thresholds its
    bisection finds (the same as the library's), and a bad setting is one line and exit 2."""
    import pandas as pd
    from helpers.cli import run_main

    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=push3d", "humanoid3d.magnitude=400",
                                "humanoid3d.direction=180", f"hydra.run.dir={tmp_path / 'push'}")
    assert status == 0, err
    assert re.search(r"^fell=True t_fall=\d+\.\d+ s first_contact=\S+ fall_direction=1[5-9]\d\.\d deg$", out,
                     re.MULTILINE), out
    status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=calibrate3d", "humanoid3d.azimuths=[90]",
                                "humanoid3d.tolerance_abrupt=8", "humanoid3d.tolerance_incipient=2",
                                f"hydra.run.dir={tmp_path / 'cal'}")
    assert status == 0, err
    table = pd.read_csv(tmp_path / "cal" / "thresholds.csv")
    assert list(table["kind"]) == ["abrupt", "incipient"] and (table["azimuth"] == 90.0).all()
    expected = fall_threshold(build_humanoid("g1"), 90.0, "abrupt", tolerance=8.0, high=1500.0)
    assert (table.loc[0, "largest_safe"], table.loc[0, "smallest_fall"]) == pytest.approx(expected)
    for override, message in [("humanoid3d.direction=nan", "humanoid3d.direction must be a finite number, got nan"),
                              ("humanoid3d.magnitude=-3", "humanoid3d.magnitude must be >= 0 N"),
                              ("humanoid3d.onset=9", "humanoid3d.onset must be in [0, humanoid3d.t_final=6.0)")]:
        status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=push3d", override,
                                    f"hydra.run.dir={tmp_path / 'bad'}")
        lines = err.strip().splitlines()
        assert status == 2 and len(lines) == 1 and message in lines[0], (override, err)
