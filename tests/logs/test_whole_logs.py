"""A whole robot's recordings read through its kinematics (falldet/logs/kinematics.py, whole_logs.py and
ros/read_whole.py).

- The leak: Talos's torso joint moving above the pelvis under still feet moves the IMU; the planar reading through
  the URDF keeps the foot angle and its rate still, where a constant IMU offset credits the motion to the foot.
- Leaning with the feet flat (Pinocchio's forward kinematics of the whole Talos), the pelvis pitch read from the
  IMU through the torso joints is the planar torso angle ankle + knee + hip of the reduction's joints.
- A foot sensor's wrench in its frame and the sole's wrench are one rigid transform apart, and back.
- Bags as robots write them (G1: three JointState topics, IMU and wrenches at their own rates, jittered clocks, a
  hole, no /tf): each signal at each model instant is the source's at its topic's last stamp at or before it.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from omegaconf import OmegaConf
from scipy.spatial.transform import Rotation

from falldet.errors import ConfigError, DatasetError
from falldet.experiments.runs.pipeline import whole_body
from falldet.logs.kinematics import RobotKinematics
from falldet.logs.resample import resample
from falldet.logs.ros.check_map import topic_joints
from falldet.logs.ros.frames import quaternion_to_pitch
from falldet.logs.whole_logs import (
    imu_columns,
    layout_of,
    planar_log,
    samples_to_whole_logs,
    with_chain_rates,
    wrench_columns,
)
from falldet.robots.reduce.humanoids import humanoid_spec
from falldet.schema import JOINT_NAMES

PERIOD = 0.03
NS = 1_000_000_000


@pytest.fixture(scope="module")
def talos() -> RobotKinematics:
    return RobotKinematics(whole_body("talos"))


def index_q(model: pin.Model, joint: str) -> int:
    return model.joints[model.getJointId(joint)].idx_q


def talos_log(kin: RobotKinematics, t: np.ndarray, angles: dict[str, np.ndarray], rates: dict[str, np.ndarray]
              ) -> pd.DataFrame:
    """A whole Talos's log of joint trajectories with the left sole kept flat on the floor (heading 0.7 rad): the
    IMU's orientation and rate by Pinocchio's forward kinematics of the free-floating model, the feet loaded."""
    model, data = kin.model, kin.model.createData()
    spec = humanoid_spec("talos")
    imu, sole = model.getFrameId("imu_link"), model.getFrameId("leg_left_6_link")
    heading = Rotation.from_euler("z", 0.7).as_matrix()
    joints = kin.joint_names()
    rows = []
    for k in range(len(t)):
        q, v = pin.neutral(model), np.zeros(model.nv)
        for joint in joints:
            q[index_q(model, joint)] = angles.get(joint, np.full(len(t), spec.posture.get(joint, 0.0)))[k]
            if joint in rates:
                v[model.joints[model.getJointId(joint)].idx_v] = rates[joint][k]
        pin.framesForwardKinematics(model, data, q)
        base = heading @ data.oMf[sole].rotation.T  # the base turned so that the sole lies flat
        q[3:7] = pin.Quaternion(base).coeffs()
        # the base's angular velocity that keeps the sole's orientation still: w_base = -(sole's rate from the joints)
        pin.forwardKinematics(model, data, q, v)
        sole_rate = pin.getFrameVelocity(model, data, sole, pin.LOCAL_WORLD_ALIGNED).angular
        v[3:6] = base.T @ -sole_rate
        pin.forwardKinematics(model, data, q, v)
        placement = pin.updateFramePlacement(model, data, imu)
        quat = pin.Quaternion(placement.rotation).coeffs()
        rate = pin.getFrameVelocity(model, data, imu, pin.LOCAL).angular
        row = {"trajectory_id": 0, "t": t[k], **{f"meas_q_{j}": q[index_q(model, j)] for j in joints},
               **{f"meas_v_{j}": v[model.joints[model.getJointId(j)].idx_v] for j in joints}}
        row |= dict(zip(imu_columns("imu_link"), [*quat, *rate, 0.0, 0.0, 9.81], strict=True))
        for frame in ("leg_left_6_link", "leg_right_6_link"):
            row |= dict(zip(wrench_columns(frame), [0.0, 0.0, 450.0, 0.0, 0.0, 0.0], strict=True))
        rows.append(row)
    return pd.DataFrame(rows)


def test_a_torso_joint_moving_under_still_feet_stays_out_of_the_foot(talos) -> None:
    """torso_2_joint swings 11 mrad at 5 Hz (0.35 rad/s) above the pelvis, the legs at half_sitting, recorded at
    500 Hz and held at the model's 0.03 s: through the URDF the foot angle (pelvis pitch - ankle - knee - hip) stays
    0, and its rate within what the encoder's backward differences at 500 Hz follow (half an interval times the
    joint's acceleration, 0.011 rad/s); with the old constant offset the foot would swing with the joint, its rate
    by the joint's whole 0.35 rad/s."""
    t = np.arange(1500) / 500.0
    standing = humanoid_spec("talos").posture["torso_2_joint"]
    w = 2 * math.pi * 5.0
    swing = 0.011 * np.sin(w * t)
    log = talos_log(talos, t, {"torso_2_joint": standing + swing}, {"torso_2_joint": 0.011 * w * np.cos(w * t)})
    layout = layout_of(list(log.columns), "the log")
    layout.check(talos, "the log")
    samples, chain = with_chain_rates(log, layout, talos)
    assert chain == ["chain_v_torso_1_joint", "chain_v_torso_2_joint"]
    held = resample(samples, PERIOD, [*layout.columns, *chain])
    planar = planar_log(held, layout, talos, (-0.1, 0.12))
    foot = planar["meas_imu_pitch"] - sum(planar[f"meas_{j}"] for j in JOINT_NAMES)
    foot_rate = planar["meas_imu_rate"] - sum(planar[f"meas_v_{j}"] for j in JOINT_NAMES)
    assert np.max(np.abs(foot)) < 1e-9
    bound = 0.5 / 500.0 * 0.011 * w**2  # half an interval times the largest acceleration
    assert np.max(np.abs(foot_rate.iloc[1:])) < 1.01 * bound and bound < 0.012
    assert np.max(np.abs(planar[[f"meas_{j}" for j in JOINT_NAMES]].to_numpy())) < 1e-12  # the legs still
    # the leak, as a constant offset reads it: the IMU frame's pitch (x left, z down) less the standing offset
    quats = held[imu_columns("imu_link")[:4]].to_numpy()
    constant = quaternion_to_pitch(quats, "x", "-z") - standing
    assert np.max(np.abs(constant - swing[np.round(held["t"].to_numpy() * 500).astype(int)])) < 1e-6
    assert np.max(np.abs(constant)) > 0.0105
    assert np.max(np.abs(log["meas_imu_imu_link_wx"])) > 0.34  # the IMU's rate about its left axis: the joint's
    # both feet carry 450 N at the ankle: the sole's point under the ankle takes it all, heel and toe by the lever
    np.testing.assert_allclose(planar["meas_f_heel_z"] + planar["meas_f_toe_z"], 900.0, atol=1e-9)


def test_leaning_with_the_feet_flat_the_pelvis_pitch_is_the_planar_torso_angle(talos) -> None:
    """Both legs' pitch joints moved (feet kept flat), the torso joints moved too: the pitch read from the IMU
    through torso_1 and torso_2 is ankle + knee + hip of the reduction's planar joints, and standing it is 0."""
    spec = humanoid_spec("talos")
    t = np.arange(40) * PERIOD
    ramp = np.linspace(0.0, 1.0, len(t))
    angles = {}
    for (left, right), delta in zip((spec.ankle, spec.knee, spec.hip), (0.1, 0.25, -0.3), strict=True):
        angles[left] = angles[right] = spec.posture[left] + delta * ramp
    angles["torso_1_joint"] = 0.2 * ramp
    angles["torso_2_joint"] = spec.posture["torso_2_joint"] + 0.15 * ramp
    log = talos_log(talos, t, angles, {})
    planar = planar_log(log, layout_of(list(log.columns), "the log"), talos, (-0.1, 0.12))
    torso = sum(planar[f"meas_{j}"] for j in JOINT_NAMES)
    np.testing.assert_allclose(planar["meas_imu_pitch"], torso, atol=1e-9)
    assert planar["meas_imu_pitch"].iloc[0] == pytest.approx(0.0, abs=1e-12)
    assert torso.iloc[-1] == pytest.approx(-(0.1 + 0.25 - 0.3), abs=1e-12)  # q_planar = -(q - q_standing)


def test_a_sensor_wrench_and_the_sole_wrench_are_one_rigid_transform(talos) -> None:
    """The sole-centre wrench of the reading is the reading moved by hand (the sensor frame is the sole's link:
    the same axes, the moment about the centre m - c x f), and back to the reading exactly."""
    rng = np.random.default_rng(3)
    reading = rng.normal(size=(5, 6)) * [30, 30, 400, 5, 5, 2]
    centre = np.asarray(talos.body.soles[0].centre)
    sole = talos.sensor_to_sole("leg_left_6_link", 0, reading)
    np.testing.assert_allclose(sole[:, :3], reading[:, :3], atol=1e-12)
    np.testing.assert_allclose(sole[:, 3:], reading[:, 3:] - np.cross(centre, reading[:, :3]), atol=1e-9)
    np.testing.assert_allclose(talos.sole_to_sensor("leg_left_6_link", 0, sole), reading, atol=1e-9)
    with pytest.raises(ConfigError, match="the left foot's sensor frame arm_left_7_link is off the feet"):
        talos.check_wrench_frames(["arm_left_7_link", "leg_right_6_link"], "ros.feet.wrenches")
    with pytest.raises(ConfigError, match="has no link or frame 'imu_lnk'"):
        talos.check_imu("imu_lnk", talos.joint_names(), "ros.imu.link")
    with pytest.raises(ConfigError, match=r"connected to the base through joints \['torso_1_joint'\] that the "):
        talos.check_imu("imu_link", [j for j in talos.joint_names() if j != "torso_1_joint"], "the logs")


# ----------------------------------------------------------------------------- bags as robots write them
@pytest.fixture(scope="module")
def g1_source():
    """A whole G1 pushed from its left, measured (sensors=realistic), as a whole robot's log."""
    from falldet.mujoco.humanoid.simulate import simulate_humanoid
    from falldet.robots.config import RobotConfig, RobotModel
    from falldet.sim.blocks.sensors import SensorKind, SensorsConfig
    from falldet.sim.config import ScenarioConfig

    cfg = ScenarioConfig(robot=RobotConfig(name="g1", model=RobotModel.whole),
                         sensors=SensorsConfig(kind=SensorKind.realistic))
    cfg.fault.magnitude, cfg.fault.direction, cfg.fault.onset, cfg.sim.t_final = 60.0, 90.0, 1.0, 2.5
    kin = RobotKinematics(whole_body("g1"))
    samples = simulate_humanoid(cfg).samples.assign(trajectory_id=5)
    return samples_to_whole_logs(samples, kin, ("left_ankle_roll_link", "right_ankle_roll_link")), kin


def write_robot_bag(path, source: pd.DataFrame, cfg, clocks: dict[str, np.ndarray],
                    groups: dict[str, list[str]] | None = None) -> None:
    """The source log's signals, linearly interpolated, on the map's topics at each topic's own stamps (s); the
    joints on the topics of ``groups`` (default: as the map's patterns give them)."""
    from rosbags.rosbag2 import Writer

    from falldet.logs.ros.rosbags_lib import typestore

    ts, t_src = typestore(), source["t"].to_numpy()
    types = ts.types
    base = 1_750_000_000 * NS

    def at(columns: list[str], t: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(t, t_src, source[c].to_numpy()) for c in columns])

    def head(t: float):
        ns = base + round(t * NS)
        return types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS),
                                            frame_id=""), ns

    vec = types["geometry_msgs/msg/Vector3"]
    joints = [c[len("meas_q_"):] for c in source.columns if c.startswith("meas_q_")]
    with Writer(path, version=9) as writer:
        for topic, names in (groups or topic_joints(cfg, joints)).items():
            c = writer.add_connection(topic, "sensor_msgs/msg/JointState", typestore=ts)
            values = at([f"meas_q_{n}" for n in names], clocks[topic])
            for k, t in enumerate(clocks[topic]):
                header, ns = head(t)
                msg = types["sensor_msgs/msg/JointState"](header=header, name=names, position=values[k],
                                                          velocity=np.zeros(0), effort=np.zeros(0))
                writer.write(c, ns, ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
        c = writer.add_connection(cfg.imu.topic, "sensor_msgs/msg/Imu", typestore=ts)
        imu = at(imu_columns(cfg.imu.link), clocks[cfg.imu.topic])
        imu[:, :4] /= np.linalg.norm(imu[:, :4], axis=1, keepdims=True)
        for k, t in enumerate(clocks[cfg.imu.topic]):
            header, ns = head(t)
            x, y, z, w = imu[k, :4]
            msg = types["sensor_msgs/msg/Imu"](
                header=header, orientation=types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
                orientation_covariance=np.zeros(9), angular_velocity=vec(*imu[k, 4:7]),
                angular_velocity_covariance=np.zeros(9), linear_acceleration=vec(*imu[k, 7:10]),
                linear_acceleration_covariance=np.zeros(9))
            writer.write(c, ns, ts.serialize_cdr(msg, "sensor_msgs/msg/Imu"))
        for sensor in cfg.feet.wrenches:
            c = writer.add_connection(sensor.topic, "geometry_msgs/msg/WrenchStamped", typestore=ts)
            values = at(wrench_columns(sensor.frame), clocks[sensor.topic])
            for k, t in enumerate(clocks[sensor.topic]):
                header, ns = head(t)
                msg = types["geometry_msgs/msg/WrenchStamped"](header=header, wrench=types["geometry_msgs/msg/Wrench"](
                    force=vec(*values[k, :3]), torque=vec(*values[k, 3:])))
                writer.write(c, ns, ts.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped"))


def clock(t0: float, t1: float, rate: float, rng: np.random.Generator, hole: tuple[float, float] | None = None
          ) -> np.ndarray:
    """Stamps at ``rate`` Hz from ``t0`` with up to 20 % of an interval of jitter, none inside ``hole``."""
    t = t0 + np.arange(int((t1 - t0) * rate)) / rate + rng.uniform(0, 0.2 / rate, int((t1 - t0) * rate))
    return t[~((t > hole[0]) & (t < hole[1]))] if hole else t


def test_bags_as_robots_write_them_hold_each_topic_at_its_last_stamp(g1_source, compose_config, tmp_path) -> None:
    """The G1 map's three JointState topics (500, 200 and 100 Hz, the arms with a 50 ms hole), the IMU at 400 Hz
    and the wrenches at 250 Hz and 1 kHz, each on its own jittered clock: read and held at the model's instants,
    every column is the source's at its topic's last stamp at or before the instant (the IMU's orientation
    normalised as written)."""
    pytest.importorskip("rosbags")
    from falldet.logs.ros.read import read_bags

    source, kin = g1_source
    cfg = OmegaConf.to_object(compose_config("ros=g1_3d")).ros
    rng = np.random.default_rng(7)
    t0, t1 = float(source["t"].iloc[0]), float(source["t"].iloc[-1])
    topics = [t.topic for t in cfg.joint_topics]
    clocks = {topics[0]: clock(t0, t1, 500.0, rng), topics[1]: clock(t0 + 0.001, t1, 200.0, rng),
              topics[2]: clock(t0 + 0.002, t1, 100.0, rng, hole=(1.2, 1.25)), cfg.imu.topic: clock(t0, t1, 400.0, rng),
              cfg.feet.wrenches[0].topic: clock(t0 + 0.003, t1, 250.0, rng),
              cfg.feet.wrenches[1].topic: clock(t0, t1, 1000.0, rng)}
    write_robot_bag(tmp_path / "g1_00005", source, cfg, clocks)
    logs = read_bags([tmp_path / "g1_00005"], cfg, foot_points=(0.0, 0.0), period=PERIOD, n_window=10, t_start=0.5)
    assert logs.stamps == "acquisition" and logs.trajectory_ids.tolist() == [5]
    layout = layout_of(list(logs.samples.columns), "the bag")
    layout.check(kin, "the bag")
    assert not layout.rates  # velocities: false, the G1 map's: filtered from the encoders at the model's period
    origin = min(float(c[0]) for c in clocks.values())
    held = resample(logs.samples, PERIOD, layout.columns)
    instants = held["t"].to_numpy() + origin  # on the source's clock
    t_src = source["t"].to_numpy()
    groups = {topic: [f"meas_q_{j}" for j in joints]
              for topic, joints in topic_joints(cfg, list(layout.joints)).items()}
    groups[cfg.imu.topic] = imu_columns(cfg.imu.link)
    for sensor in cfg.feet.wrenches:
        groups[sensor.topic] = wrench_columns(sensor.frame)
    for topic, columns in groups.items():
        stamps = clocks[topic]
        last = stamps[np.searchsorted(stamps, instants + 1e-9, side="right") - 1]
        expected = np.column_stack([np.interp(last, t_src, source[c].to_numpy()) for c in columns])
        if topic == cfg.imu.topic:
            expected[:, :4] /= np.linalg.norm(expected[:, :4], axis=1, keepdims=True)
        np.testing.assert_allclose(held[columns].to_numpy(), expected, rtol=0, atol=1e-7, err_msg=topic)
    assert held["t"].iloc[0] >= max(float(c[0]) for c in clocks.values()) - origin - 1e-9  # all have a value


def test_a_joint_on_two_topics_and_a_hole_are_one_line(g1_source, compose_config, tmp_path) -> None:
    pytest.importorskip("rosbags")
    from falldet.logs.ros.read import read_bags

    source, _ = g1_source
    cfg = OmegaConf.to_object(compose_config("ros=g1_3d")).ros
    rng = np.random.default_rng(1)
    t0, t1 = float(source["t"].iloc[0]), float(source["t"].iloc[-1])
    clocks = {t.topic: clock(t0, t1, 100.0, rng) for t in cfg.joint_topics}
    clocks |= {cfg.imu.topic: clock(t0, t1, 100.0, rng)} | {s.topic: clock(t0, t1, 100.0, rng)
                                                            for s in cfg.feet.wrenches}
    joints = [c[len("meas_q_"):] for c in source.columns if c.startswith("meas_q_")]
    groups = topic_joints(cfg, joints)
    groups[cfg.joint_topics[1].topic].append("left_knee_joint")  # the knee on the legs' and the waist's topics
    write_robot_bag(tmp_path / "twice_1", source, cfg, clocks, groups)
    with pytest.raises(DatasetError) as excinfo:
        read_bags([tmp_path / "twice_1"], cfg, foot_points=(0.0, 0.0), period=PERIOD, n_window=10, t_start=0.5)
    assert str(excinfo.value) == ("bag twice_1: joint left_knee_joint is published on two JointState topics, "
                                  "/g1/legs/joint_states and /g1/waist/joint_states; each joint on one")
    clocks[cfg.imu.topic] = clock(t0, t1, 100.0, rng, hole=(1.0, 1.1))
    write_robot_bag(tmp_path / "hole_2", source, cfg, clocks)
    with pytest.raises(DatasetError) as excinfo:
        read_bags([tmp_path / "hole_2"], cfg, foot_points=(0.0, 0.0), period=PERIOD, n_window=10, t_start=0.5)
    message = str(excinfo.value)
    assert "\n" not in message and message.startswith("bag hole_2, topic /g1/imu/pelvis, message")
    assert "longer than 2 model periods (0.06 s)" in message


def as_logs(source: pd.DataFrame):
    from falldet.logs.tables import LogSet

    return LogSet(source.assign(_file="g1_00005.parquet", _row=np.arange(len(source))), (), None, "g1")


def test_a_whole_log_in_the_wrong_units_or_frame_is_one_line(g1_source, caplog) -> None:
    """The whole robot's plausibility against its URDF (falldet/logs/whole_plausibility.py): the simulated log
    passes without a warning; a joint in degrees, the wrenches in kN, the specific force in g and an IMU whose world
    frame has z down are each refused with the likely cause."""
    from falldet.logs.whole_logs import check_whole_logs

    source, kin = g1_source
    with caplog.at_level("WARNING", logger="falldet.logs"):
        layout = check_whole_logs(as_logs(source), PERIOD, kin)
    assert not caplog.records and layout.imu_link == "imu_in_pelvis"
    knee = "meas_q_left_knee_joint"
    bad = {
        "degrees instead of radians?": source.assign(**{knee: np.rad2deg(source[knee])}),
        "kN instead of N?": source.assign(**{c: source[c] / 1000 for c in source.columns if c.startswith("meas_ft_")}),
        "g instead of m/s^2?": source.assign(**{c: source[c] / 9.81 for c in imu_columns("imu_in_pelvis")[7:]}),
        "z down?": source.assign(**dict(zip(imu_columns("imu_in_pelvis")[:4], (
            Rotation.from_euler("x", math.pi) * Rotation.from_quat(source[imu_columns("imu_in_pelvis")[:4]].to_numpy())
        ).as_quat().T, strict=True))),
    }
    for cause, frame in bad.items():
        with pytest.raises(DatasetError) as excinfo:
            check_whole_logs(as_logs(frame), PERIOD, kin)
        message = str(excinfo.value)
        assert "\n" not in message and message.startswith("log g1_00005.parquet, trajectory 5, row")
        assert cause in message, message
