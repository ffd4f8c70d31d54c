"""Bags of a whole 3D robot as its drivers write them (every joint, the IMU of its link, the ankle sensors, stamped
when measured), read back with rosbags and through the planar map ``ros=talos`` (the whole URDF's kinematics) as a
planar model reads them."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

pytest.importorskip("rosbags")
from rosbags.rosbag2 import Reader  # noqa: E402

from falldet.experiments.runs.detect_whole import with_rates  # noqa: E402
from falldet.logs.kinematics import RobotKinematics  # noqa: E402
from falldet.logs.resample import resample  # noqa: E402
from falldet.logs.ros.read import read_bags  # noqa: E402
from falldet.logs.ros.rosbags_lib import typestore  # noqa: E402
from falldet.logs.ros.write_whole import write_whole_bag  # noqa: E402
from falldet.logs.whole_logs import layout_of, planar_log, samples_to_whole_logs  # noqa: E402
from falldet.mujoco.humanoid.sensing import whole_body  # noqa: E402
from falldet.mujoco.humanoid.simulate import simulate_humanoid, standing_humanoid  # noqa: E402
from falldet.robots.config import RobotConfig, RobotModel  # noqa: E402
from falldet.robots.model import Robot  # noqa: E402
from falldet.robots.packaged import packaged_urdf  # noqa: E402
from falldet.robots.reduce.humanoids import humanoid_spec  # noqa: E402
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
    """ros=talos_3d: every joint by name on /joint_states, the IMU of imu_link with its specific force, each ankle
    sensor in leg_*_6_link about its origin, stamped when measured: the data set's rows less the one-sample delay."""
    samples, body = talos_trajectory
    ros = OmegaConf.to_object(compose_config("ros=talos_3d")).ros
    log = samples_to_whole_logs(samples, RobotKinematics(body), ("leg_left_6_link", "leg_right_6_link"))
    bag = write_whole_bag(tmp_path / "trajectory_00003", log, ros, delay=0.03)
    ts = typestore()
    with Reader(bag) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert set(topics) == {"/joint_states", "/base_imu", "/left_ankle_ft", "/right_ankle_ft"}
        messages = {t: [ts.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(connections=[c])]
                    for t, c in topics.items()}
    joints = [c[len("meas_q_"):] for c in samples.columns if c.startswith("meas_q_")]
    measured = samples.dropna(subset=["meas_imu_qw"]).reset_index(drop=True)  # published from t = 0.03 s
    assert measured["t"].iloc[0] == pytest.approx(0.03) and len(messages["/joint_states"]) == len(measured)
    first = messages["/joint_states"][1]
    assert list(first.name) == joints and len(joints) == standing_humanoid("talos")[0].model.nu
    np.testing.assert_allclose(first.position, measured[[f"meas_q_{j}" for j in joints]].iloc[1], atol=0)
    stamp = messages["/joint_states"][0].header.stamp
    assert (stamp.sec, stamp.nanosec) == (0, 0)  # acquired at t = 0, published (the data set's row) at 0.03 s
    imu = messages["/base_imu"][40]
    assert np.linalg.norm([imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z]) > 9.0
    row = measured.iloc[40]
    for foot, sole in zip(FEET, body.soles, strict=True):
        wrench = messages[f"/{foot}_ankle_ft"][40].wrench
        force = np.array([row[f"meas_{foot}_f{a}"] for a in "xyz"])
        moment = np.array([wrench.torque.x, wrench.torque.y, wrench.torque.z])
        # about the ankle link's origin: the sole-centre moment plus the centre's arm, recomputed here
        expected = np.array([row[f"meas_{foot}_m{a}"] for a in "xyz"]) + np.cross(sole.centre, force)
        np.testing.assert_allclose(moment, expected, rtol=1e-12, atol=1e-9)


def test_the_planar_map_reads_a_whole_bag_as_the_reduction(talos_trajectory, compose_config, tmp_path) -> None:
    """Through ros=talos (the whole URDF's kinematics): the times the data set's once the delay is added back, each
    planar joint the mean of the two legs' pitch encoders from half_sitting (q_planar = -(q - q_standing),
    computed here from the spec), the feet's normal load the measured one, and, standing, the pelvis pitch about 0
    (the IMU's bias and noise)."""
    samples, body = talos_trajectory
    kin = RobotKinematics(body)
    log = samples_to_whole_logs(samples, kin, ("leg_left_6_link", "leg_right_6_link"))
    write_whole_bag(tmp_path / "trajectory_00003", log, OmegaConf.to_object(compose_config("ros=talos_3d")).ros,
                    delay=0.03)
    ros = OmegaConf.to_object(compose_config("ros=talos")).ros
    logs = read_bags([tmp_path / "trajectory_00003"], ros, foot_points=(0.0, 0.0), period=0.03, n_window=10,
                     t_start=2.0)
    assert logs.stamps == "acquisition" and logs.samples["t"].iloc[0] == 0.0
    layout = layout_of(list(logs.samples.columns), "the bag")
    held, layout = with_rates(resample(logs.samples.assign(t=logs.samples["t"] + 0.03), 0.03, layout.columns),
                              layout, 0.03, 10.0)
    heel, toe = Robot.from_urdf(packaged_urdf("talos")).foot_points()
    planar = planar_log(held, layout, kin, (float(heel[0]), float(toe[0])))
    measured = samples.dropna(subset=["meas_imu_qw"]).reset_index(drop=True)
    np.testing.assert_allclose(planar["t"], measured["t"], atol=1e-9)
    spec = humanoid_spec("talos")
    for joint, pair in zip(("ankle", "knee", "hip"), (spec.ankle, spec.knee, spec.hip), strict=True):
        expected = -(measured[[f"meas_q_{n}" for n in pair]].mean(axis=1) - spec.posture[pair[0]])
        np.testing.assert_allclose(planar[f"meas_{joint}"], expected, atol=1e-12)
    load = planar["meas_f_heel_z"] + planar["meas_f_toe_z"]
    np.testing.assert_allclose(load, sum(measured[f"meas_{foot}_fz"] for foot in FEET), rtol=1e-9, atol=1e-6)
    standing = planar["t"] < 2.0
    assert planar.loc[standing, "meas_imu_pitch"].abs().max() < 0.012  # the IMU bias (a few mrad) and its noise
