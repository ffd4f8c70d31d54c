"""Bags of a whole 3D robot as its drivers write them (every joint, the IMU of its link, the ankle sensors), read
back with rosbags and through the planar map ``ros=talos`` as a planar model would read them."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

pytest.importorskip("rosbags")
from rosbags.rosbag2 import Reader  # noqa: E402

from falldet.logs.ros.read import read_bags  # noqa: E402
from falldet.logs.ros.rosbags_lib import typestore  # noqa: E402
from falldet.logs.ros.write_whole import write_whole_bag  # noqa: E402
from falldet.mujoco.humanoid.sensing import whole_body  # noqa: E402
from falldet.mujoco.humanoid.simulate import simulate_humanoid, standing_humanoid  # noqa: E402
from falldet.robots.config import RobotConfig, RobotModel  # noqa: E402
from falldet.robots.model import Robot  # noqa: E402
from falldet.robots.packaged import packaged_urdf  # noqa: E402
from falldet.schema import FEET  # noqa: E402
from falldet.sim.blocks.sensors import SensorKind, SensorsConfig  # noqa: E402
from falldet.sim.config import ScenarioConfig  # noqa: E402


@pytest.fixture(scope="module")
def talos_trajectory():
    cfg = ScenarioConfig(robot=RobotConfig(name="talos", model=RobotModel.whole),
                         sensors=SensorsConfig(kind=SensorKind.realistic))
    cfg.fault.magnitude, cfg.fault.direction, cfg.fault.onset, cfg.sim.t_final = 200.0, 90.0, 2.2, 3.5
    return simulate_humanoid(cfg).samples.assign(trajectory_id=3), whole_body(standing_humanoid("talos")[0])


def test_a_whole_bag_holds_every_joint_the_imu_and_the_ankle_wrenches(talos_trajectory, compose_config,
                                                                       tmp_path) -> None:
    samples, body = talos_trajectory
    ros = OmegaConf.to_object(compose_config("ros=talos")).ros
    bag = write_whole_bag(tmp_path / "trajectory_00003", samples, body, ros)
    ts = typestore()
    with Reader(bag) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert set(topics) == {"/joint_states", "/base_imu", "/left_ankle_ft", "/right_ankle_ft"}
        messages = {t: [ts.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(connections=[c])]
                    for t, c in topics.items()}
    joints = [c[len("meas_q_"):] for c in samples.columns if c.startswith("meas_q_")]
    first = messages["/joint_states"][1]
    assert list(first.name) == joints and len(joints) == standing_humanoid("talos")[0].model.nu
    np.testing.assert_allclose(first.position, samples[[f"meas_q_{j}" for j in joints]].iloc[1], atol=0)
    assert messages["/joint_states"][0].header.stamp.sec == 0  # the first row carries the first measurement
    imu = messages["/base_imu"][40]
    assert np.linalg.norm([imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z]) > 9.0
    row = samples.iloc[40]
    for foot, sole in zip(FEET, body.soles, strict=True):
        wrench = messages[f"/{foot}_ankle_ft"][40].wrench
        force = np.array([row[f"meas_{foot}_f{a}"] for a in "xyz"])
        moment = np.array([wrench.torque.x, wrench.torque.y, wrench.torque.z])
        # about the ankle link's origin: the sole-centre moment plus the centre's arm, recomputed here
        expected = np.array([row[f"meas_{foot}_m{a}"] for a in "xyz"]) + np.cross(sole.centre, force)
        np.testing.assert_allclose(moment, expected, rtol=1e-12, atol=1e-9)


def test_the_planar_map_reads_a_whole_bag_as_the_reduction(talos_trajectory, compose_config, tmp_path) -> None:
    """Through ros=talos: each planar joint the map's mean of the two legs' pitch encoders, the feet's normal
    load the measured one, and, standing, the IMU pitch about 0 (the mounting the map's offset removes)."""
    samples, body = talos_trajectory
    ros = OmegaConf.to_object(compose_config("ros=talos")).ros
    write_whole_bag(tmp_path / "trajectory_00003", samples, body, ros)
    heel, toe = Robot.from_urdf(packaged_urdf("talos")).foot_points()
    logs = read_bags([tmp_path / "trajectory_00003"], ros, foot_points=(float(heel[0]), float(toe[0])), period=0.03,
                     n_window=10, t_start=2.0).samples
    assert len(logs) == len(samples) and logs["t"].iloc[0] == 0.0
    measured = samples.bfill()
    for joint in ("ankle", "knee", "hip"):
        jmap = getattr(ros, joint)
        expected = jmap.sign * (measured[[f"meas_q_{n}" for n in jmap.names]].mean(axis=1) - jmap.offset)
        np.testing.assert_allclose(logs[f"meas_{joint}"], expected, atol=1e-12)
    load = logs["meas_f_heel_z"] + logs["meas_f_toe_z"]
    np.testing.assert_allclose(load, sum(measured[f"meas_{foot}_fz"] for foot in FEET), rtol=1e-9, atol=1e-6)
    standing = logs["t"] < 2.0
    assert logs.loc[standing, "meas_imu_pitch"].abs().max() < 0.012  # the IMU bias (a few mrad) and its noise
