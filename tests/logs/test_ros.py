"""ROS 2 bags in and out (docs/logs.md, "ROS 2 bags"), with rosbags' real writer and reader and both storages.

- ``+experiment=export`` bags read back as the same log as the Parquet logs of the same data set (default suite),
  and ``+experiment=detect`` on them declares exactly when it does on the Parquet logs (slow: trains a model);
- a bag with a 3D robot's names (Talos: left and right pitch joints, its IMU frame turned and yawed, one 6-axis
  wrench per ankle, every topic at its own rate and clock) maps to the planar signals of the source table within
  the resampling error;
- a hand-written map of axes and offsets for Talos (how a robot falldet has no whole model of is mapped): its signs,
  offsets and sensor position against Pinocchio on the 3D model (a standing sample and leaning postures);
- each bad bag gives its one line.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.cli import run_app, run_main, strict_json
from omegaconf import OmegaConf
from scipy.spatial.transform import Rotation

pytest.importorskip("rosbags")

from rosbags.rosbag2 import Reader, StoragePlugin, Writer  # noqa: E402

from falldet.data.generate import generate_dataset  # noqa: E402
from falldet.data.store import read_dataset  # noqa: E402
from falldet.errors import ConfigError, DatasetError, FalldetError  # noqa: E402
from falldet.experiments.app.jobs import job_runner  # noqa: E402
from falldet.logs.resample import model_samples, resample  # noqa: E402
from falldet.logs.ros.discover import bag_paths  # noqa: E402
from falldet.logs.ros.read import read_bags  # noqa: E402
from falldet.logs.ros.rosbags_lib import typestore  # noqa: E402
from falldet.logs.ros.topic_map import IMU_TYPE, JOINT_STATE_TYPE, WRENCH_TYPE  # noqa: E402
from falldet.logs.ros.write import write_bag  # noqa: E402
from falldet.logs.tables import check_logs, outcomes_of, read_logs, samples_to_logs  # noqa: E402
from falldet.robots.model import Robot  # noqa: E402
from falldet.robots.packaged import packaged_urdf  # noqa: E402
from falldet.schema import LOG_MEASURED_COLUMNS, MEASURED_COLUMNS  # noqa: E402

#: A small realistic data set (4 trajectories, 4.5 s: two windows past the transient cut and more).
SMALL_REALISTIC = ("sensors=realistic", "dataset.n_per_fault=2", "dataset.chunk_size=2", "dataset.t_final=4.5",
                   "parallel.n_jobs=1")
PERIOD, N_WINDOW, T_START = 0.03, 10, 2.0
NS = 1_000_000_000


@pytest.fixture(scope="module")
def data(tmp_path_factory, compose_config) -> dict:
    """The small realistic data set's tables, its root, and biped4's heel and toe x."""
    root = tmp_path_factory.mktemp("ros") / "datasets"
    cfg = OmegaConf.to_object(compose_config(*SMALL_REALISTIC, f"dataset.root={root}"))
    trajectories, samples = read_dataset(generate_dataset(cfg.scenario(), cfg.dataset, progress=False,
                                                          variability=cfg.variability))
    heel, toe = Robot.from_urdf().foot_points()
    return {"root": root, "trajectories": trajectories, "samples": samples, "feet": (float(heel[0]), float(toe[0]))}


def ros_map(compose_config, name: str = "falldet", *overrides: str):
    return OmegaConf.to_object(compose_config(f"ros={name}", *overrides)).ros


def read(bags, cfg, feet, **kw):
    return read_bags(bags, cfg, foot_points=feet, period=PERIOD, n_window=N_WINDOW, t_start=T_START, **kw)


# ----------------------------------------------------------------------------- round trip
@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_exported_bags_read_back_as_the_parquet_logs(data, compose_config, tmp_path, storage) -> None:
    """``+experiment=export`` (in-process) writes one bag per trajectory and outcomes.parquet; read through the
    falldet map they are the data set's realistic logs: the same rows and times, every signal equal (the IMU pitch
    to 1e-14 rad through its quaternion), the same resampled samples and state estimate, the same outcomes."""
    cfg = OmegaConf.to_object(compose_config("+experiment=export", *SMALL_REALISTIC, f"dataset.root={data['root']}",
                                             f"export.storage={storage}"))
    job_runner("export")(cfg, tmp_path / "run", "")
    folder = tmp_path / "run" / "bags"
    bags = bag_paths(folder)
    ids = data["trajectories"]["trajectory_id"].tolist()
    assert [b.name for b in bags] == [f"trajectory_{i:05d}" for i in ids]
    assert all((b / f"{b.name}.{'db3' if storage == 'sqlite3' else 'mcap'}").is_file() for b in bags)
    logs = read(bags, cfg.ros, data["feet"])
    expected = samples_to_logs(data["samples"], "realistic")
    got = logs.samples
    assert got["trajectory_id"].tolist() == expected["trajectory_id"].tolist()
    np.testing.assert_allclose(got["t"], expected["t"], rtol=0, atol=1e-12)
    for column in MEASURED_COLUMNS:
        tol = 1e-14 if column == "meas_imu_pitch" else 0.0
        np.testing.assert_allclose(got[column], expected[column], rtol=0, atol=tol, err_msg=column)
    pd.testing.assert_frame_equal(logs.outcomes, outcomes_of(data["trajectories"]))
    robot = Robot.from_urdf()
    parquet = tmp_path / "parquet"
    parquet.mkdir()
    expected.to_parquet(parquet / "logs.parquet")
    tables = read_logs(parquet)
    ours = model_samples(logs.samples, check_logs(logs, "realistic", PERIOD), sensing="realistic", period=PERIOD,
                         cutoff=10.0, robot=robot)
    theirs = model_samples(tables.samples, check_logs(tables, "realistic", PERIOD), sensing="realistic",
                           period=PERIOD, cutoff=10.0, robot=robot)
    for a, b in zip(ours, theirs, strict=True):
        assert list(a.columns) == list(b.columns) and np.array_equal(a["t"], b["t"])
        np.testing.assert_allclose(a.drop(columns="trajectory_id").to_numpy(float),
                                   b.drop(columns="trajectory_id").to_numpy(float), rtol=0, atol=1e-12)
    # a bare .mcap / .db3 storage file is a bag too (t and the trajectory id then from its name)
    single = read(bag_paths(next(bags[1].glob("trajectory_*.*"))), cfg.ros, data["feet"])
    assert single.trajectory_ids.tolist() == [ids[1]]
    np.testing.assert_array_equal(single.samples["meas_knee"], got.loc[got["trajectory_id"] == ids[1], "meas_knee"])


def rewrite(source: Path, target: Path, change, rename: dict[str, str] | None = None) -> Path:
    """A copy of a bag with ``change(msgtype, k, message)`` applied to the k-th message of each topic (in place)
    and topics renamed by ``rename``."""
    ts = typestore()
    rename = rename or {}
    counts: dict[str, int] = {}
    with Reader(source) as reader, Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {c.topic: writer.add_connection(rename.get(c.topic, c.topic), c.msgtype, typestore=ts)
                 for c in reader.connections}
        for conn, stamp, raw in reader.messages():
            k = counts[conn.topic] = counts.get(conn.topic, -1) + 1
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            if change(conn.msgtype, k, msg):
                raw = ts.serialize_cdr(msg, conn.msgtype)
            writer.write(conns[conn.topic], stamp, raw)
    return target


def test_fast_and_per_message_decoding_agree(data, compose_config, tmp_path, caplog) -> None:
    """A JointState topic whose name order changes from message to message is decoded message by message
    through the typestore, the same topic in one layout with numpy at fixed offsets: the same log. A standing
    first sample agrees with the map's IMU (no warning), and warns with a wrong IMU offset."""
    cfg = ros_map(compose_config)
    tid = int(data["trajectories"]["trajectory_id"].iloc[0])
    log = samples_to_logs(data["samples"][data["samples"]["trajectory_id"] == tid], "realistic")
    fixed = write_bag(tmp_path / "fixed_1", log, cfg, storage="mcap", foot_points=data["feet"])

    def shuffle(msgtype: str, k: int, msg) -> bool:
        if msgtype != JOINT_STATE_TYPE or k % 2 == 0:
            return False
        order = [2, 0, 1]
        msg.name = [msg.name[i] for i in order]
        msg.position, msg.velocity = msg.position[order], msg.velocity[order]
        return True

    shuffled = rewrite(fixed, tmp_path / "shuffled_1", shuffle)
    with caplog.at_level("WARNING", logger="falldet.logs.ros.read"):
        a = read([fixed], cfg, data["feet"]).samples
        b = read([shuffled], cfg, data["feet"]).samples
    assert not caplog.records
    pd.testing.assert_frame_equal(a.drop(columns="_file"), b.drop(columns="_file"))
    with caplog.at_level("WARNING", logger="falldet.logs.ros.read"):
        read([fixed], ros_map(compose_config, "falldet", "ros.imu.offset=0.3"), data["feet"])
    assert "yet the IMU pitch and the joints put the foot at -0.3" in caplog.text and "ros.imu.axis" in caplog.text


# ----------------------------------------------------------------------------- a 3D robot's bag
def write_messages(path: Path, topics: dict[str, tuple[str, list]], storage: str = "mcap") -> Path:
    """A bag of ``{topic: (msgtype, [(stamp_ns, message), ...])}``, messages written in stamp order."""
    ts = typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else
                StoragePlugin.SQLITE3) as writer:
        conns = {topic: writer.add_connection(topic, msgtype, typestore=ts) for topic, (msgtype, _) in topics.items()}
        queue = sorted(((ns, topic, msg) for topic, (msgtype, msgs) in topics.items() for ns, msg in msgs),
                       key=lambda m: m[0])
        for ns, topic, msg in queue:
            writer.write(conns[topic], ns, ts.serialize_cdr(msg, topics[topic][0]))
    return path


def header(ns: int, frame: str = ""):
    types = typestore().types
    return types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS),
                                        frame_id=frame)


def vec(x: float, y: float, z: float):
    return typestore().types["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


#: Talos's imu_link in torso_2_link (talos_full_v2.urdf: rpy = (pi, 0, pi/2)); torso_2_joint at half_sitting.
TALOS_IMU_RPY = (math.pi, 0.0, math.pi / 2)
TALOS_TORSO_PITCH = 0.006761
#: The ankle F/T sensors' origin in the planar foot frame (m): at the ankle axis, above the sole.
TALOS_SENSOR = np.array([0.0, 0.0, 0.107398])
TALOS_STANDING = {"leg_left_5_joint": -0.448041, "leg_left_4_joint": 0.859395, "leg_left_3_joint": -0.411354}


def talos_bag(path: Path, source: pd.DataFrame, feet: tuple[float, float], storage: str) -> dict:
    """Talos's topics from one trajectory's measured table, each signal linearly interpolated in time and sampled
    at its own rate and clock: joint states at 500 Hz (left leg = mean + d(t), right = mean - d(t), other joints
    too), the IMU at 400 Hz (a yawed robot, Talos's IMU frame), the left wrench at 250 Hz and the right at 1 kHz
    carrying 60 % and 40 % of the heel and toe forces. Returns the stamps (s of the source's clock) per topic."""
    types = typestore().types
    t_src = source["t"].to_numpy()
    base = 1_734_000_000 * NS  # wall clock

    def at(column: str, t: np.ndarray) -> np.ndarray:
        return np.interp(t, t_src, source[column].to_numpy())

    def clock(rate: float, delay: float) -> np.ndarray:
        n = int((t_src[-1] - t_src[0] - delay) * rate)
        return t_src[0] + delay + np.arange(n) / rate

    stamps = {"js": clock(500.0, 0.0), "imu": clock(400.0, 0.0013), "left": clock(250.0, 0.0021),
              "right": clock(1000.0, 0.0007)}
    ns = {k: base + np.round((v - t_src[0]) * NS).astype(np.int64) for k, v in stamps.items()}
    # joints: planar = -(mean - standing); the legs apart by +-d
    t = stamps["js"]
    d, d_rate = 0.05 * np.sin(3.0 * t), 0.15 * np.cos(3.0 * t)
    names = ["torso_1_joint", "leg_right_5_joint", "leg_left_3_joint", "leg_left_4_joint", "leg_left_5_joint",
             "leg_right_3_joint", "arm_left_1_joint", "leg_right_4_joint"]
    cols = {}
    for planar, left in (("ankle", "leg_left_5_joint"), ("knee", "leg_left_4_joint"), ("hip", "leg_left_3_joint")):
        mean = TALOS_STANDING[left] - at(f"meas_{planar}", t)
        rate = -at(f"meas_v_{planar}", t)
        right = left.replace("left", "right")
        cols[left], cols[right] = (mean + d, rate + d_rate), (mean - d, rate - d_rate)
    cols["torso_1_joint"] = cols["arm_left_1_joint"] = (np.full_like(t, 0.3), np.zeros_like(t))
    js = [(int(n), types[JOINT_STATE_TYPE](header=header(int(n)), name=names,
                                            position=np.array([cols[j][0][k] for j in names]),
                                            velocity=np.array([cols[j][1][k] for j in names]), effort=np.zeros(0)))
          for k, n in enumerate(ns["js"])]
    # IMU: world <- imu = Rz(yaw) Ry(torso pitch + torso_2's standing pitch) (torso_2 <- imu)
    t = stamps["imu"]
    pitch, rate = at("meas_imu_pitch", t), at("meas_imu_rate", t)
    yaw = 0.7
    mount = Rotation.from_euler("xyz", TALOS_IMU_RPY)  # URDF rpy: fixed axes x, y, z
    world = Rotation.from_euler("z", yaw) * Rotation.from_euler("y", (pitch + TALOS_TORSO_PITCH)[:, None]) * mount
    omega_world = np.outer(rate, [-math.sin(yaw), math.cos(yaw), 0.0])  # about the yawed robot's left axis
    omega = world.inv().apply(omega_world)
    quats = world.as_quat()
    q_t = types["geometry_msgs/msg/Quaternion"]
    imu = [(int(n), types[IMU_TYPE](header=header(int(n), "imu_link"),
                                    orientation=q_t(x=quats[k, 0], y=quats[k, 1], z=quats[k, 2], w=quats[k, 3]),
                                    orientation_covariance=np.zeros(9), angular_velocity=vec(*omega[k]),
                                    angular_velocity_covariance=np.zeros(9), linear_acceleration=vec(0, 0, 9.81),
                                    linear_acceleration_covariance=np.zeros(9)))
           for k, n in enumerate(ns["imu"])]
    # wrenches: the ground's force at heel and toe (sole, z = 0), moment about the sensor: M = sum (r_i - r_s) x f_i
    heel, toe = np.array([feet[0], 0.0, 0.0]), np.array([feet[1], 0.0, 0.0])
    wrenches = {}
    for side, share in (("left", 0.6), ("right", 0.4)):
        t = stamps[side]
        f_heel = share * np.column_stack([at("meas_f_heel_x", t), np.zeros_like(t), at("meas_f_heel_z", t)])
        f_toe = share * np.column_stack([at("meas_f_toe_x", t), np.zeros_like(t), at("meas_f_toe_z", t)])
        force = f_heel + f_toe
        moment = np.cross(heel - TALOS_SENSOR, f_heel) + np.cross(toe - TALOS_SENSOR, f_toe)
        w_t = types["geometry_msgs/msg/Wrench"]
        wrenches[f"/{side}_ankle_ft"] = (WRENCH_TYPE, [
            (int(n), types[WRENCH_TYPE](header=header(int(n), f"leg_{side}_6_link"),
                                        wrench=w_t(force=vec(*force[k]), torque=vec(*moment[k]))))
            for k, n in enumerate(ns[side])])
    write_messages(path, {"/joint_states": (JOINT_STATE_TYPE, js), "/base_imu": (IMU_TYPE, imu), **wrenches},
                   storage)
    return {k: v - t_src[0] for k, v in stamps.items()}


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_3d_robots_bag_maps_to_the_planar_signals(data, compose_config, tmp_path, storage, caplog) -> None:
    """Talos's names, frames and rates (talos_bag) through a map of axes and offsets, held at the model's instants:
    each signal is the source's at its topic's last message at or before the instant (nothing later), so within the
    source's change over one interval of that topic; heel and toe normal forces and the total tangential force exact."""
    cfg = ros_map(compose_config, "talos_axes", "ros.velocities=true")  # the legs' velocities averaged too
    heel, toe = Robot.from_urdf(packaged_urdf("talos")).foot_points()
    feet = (float(heel[0]), float(toe[0]))
    tid = int(data["trajectories"]["trajectory_id"].iloc[-1])
    source = samples_to_logs(data["samples"][data["samples"]["trajectory_id"] == tid], "realistic")
    stamps = talos_bag(tmp_path / "talos_7", source, feet, storage)
    with caplog.at_level("WARNING", logger="falldet.logs.ros.read"):
        logs = read([tmp_path / "talos_7"], cfg, feet)
    assert not caplog.records  # its standing first sample agrees with the map's IMU axis, sign and offset
    assert logs.robot == "talos" and logs.trajectory_ids.tolist() == [7]
    got = logs.samples
    assert got["t"].iloc[0] == pytest.approx(max(s[0] for s in stamps.values()), abs=1e-9)  # all have a value
    assert np.all(np.diff(got["t"]) > 0) and got["t"].iloc[-1] <= min(s[-1] for s in stamps.values()) + 1e-9
    columns = check_logs(logs, "realistic", PERIOD)
    assert set(columns) == set(MEASURED_COLUMNS)
    default = read([tmp_path / "talos_7"], ros_map(compose_config, "talos_axes"), feet).samples  # rates left out
    assert set(default.columns) & set(MEASURED_COLUMNS) == set(LOG_MEASURED_COLUMNS)
    pd.testing.assert_frame_equal(default[list(LOG_MEASURED_COLUMNS)], got[list(LOG_MEASURED_COLUMNS)])
    held = resample(got, PERIOD, columns)
    t0 = source["t"].iloc[0]
    t_src = source["t"].to_numpy()
    topic = {**{c: "js" for c in MEASURED_COLUMNS if c.startswith("meas_") and "imu" not in c and "_f_" not in c},
             "meas_imu_pitch": "imu", "meas_imu_rate": "imu"}
    for column, key in topic.items():
        last = stamps[key][np.searchsorted(stamps[key], held["t"].to_numpy() + 1e-9, side="right") - 1]
        expected = np.interp(last + t0, t_src, source[column].to_numpy())
        np.testing.assert_allclose(held[column], expected, rtol=0, atol=1e-9, err_msg=column)
        # within the resampling error: the source's largest change over one interval of the topic
        slope = np.max(np.abs(np.diff(source[column].to_numpy()) / np.diff(t_src)))
        interval = float(np.max(np.diff(stamps[key])))
        now = np.interp(held["t"].to_numpy() + t0, t_src, source[column].to_numpy())
        assert np.max(np.abs(held[column].to_numpy() - now)) <= slope * interval + 1e-9, column
    k = held["t"].to_numpy()
    left = stamps["left"][np.searchsorted(stamps["left"], k + 1e-9, side="right") - 1]
    right = stamps["right"][np.searchsorted(stamps["right"], k + 1e-9, side="right") - 1]
    for point in ("heel", "toe"):
        col = source[f"meas_f_{point}_z"].to_numpy()
        expected = 0.6 * np.interp(left + t0, t_src, col) + 0.4 * np.interp(right + t0, t_src, col)
        np.testing.assert_allclose(held[f"meas_f_{point}_z"], expected, rtol=1e-9, atol=1e-7)
    total = ["meas_f_heel_x", "meas_f_toe_x"]
    expected = sum(0.6 * np.interp(left + t0, t_src, source[c].to_numpy())
                   + 0.4 * np.interp(right + t0, t_src, source[c].to_numpy()) for c in total)
    np.testing.assert_allclose(held[total].sum(axis=1), expected, rtol=1e-9, atol=1e-7)


def test_the_talos_axes_map_against_the_3d_model(compose_config) -> None:
    """The hand-written map of Talos (ros=talos_axes) on Pinocchio's 3D Talos: its joint names, signs and offsets are
    the reduction's (the spec's leg
    pitch joints, their half_sitting angles, q_planar = -sign (q - q_standing)); standing, its IMU pitch is 0 and
    its F/T sensors are where the map says; leaning (both legs' pitch joints moved, feet flat) the IMU pitch is the
    planar torso angle ankle + knee + hip."""
    import pinocchio as pin

    from falldet.logs.ros.frames import quaternion_to_pitch
    from falldet.robots.reduce.humanoids import PITCH_JOINTS, humanoid_spec, standing

    cfg = ros_map(compose_config, "talos_axes")
    spec = humanoid_spec("talos")
    st = standing(spec)
    for kind, sign in zip(PITCH_JOINTS, spec.signs, strict=True):
        jmap = getattr(cfg, kind)
        assert jmap.names == list(getattr(spec, kind)) and jmap.sign == -sign
        assert all(jmap.offset == pytest.approx(spec.posture[n], abs=1e-12) for n in jmap.names)
    model, q0 = st.model, st.q.copy()
    imu, sole = model.getFrameId("imu_link"), model.getFrameId("left_sole_link")

    def pitch_at(q: np.ndarray) -> float:
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        # re-flatten: the world turn that brings the sole back to its standing orientation
        turn = st.data.oMf[sole].rotation @ data.oMf[sole].rotation.T
        quat = Rotation.from_matrix(turn @ data.oMf[imu].rotation).as_quat()
        return float(quaternion_to_pitch(quat[None], cfg.imu.axis, cfg.imu.up)[0] - cfg.imu.offset)

    assert pitch_at(q0) == pytest.approx(0.0, abs=1e-6)
    for side in ("left", "right"):
        placement = st.data.oMf[model.getFrameId(f"leg_{side}_6_link")]
        np.testing.assert_allclose(placement.translation[[0, 2]], cfg.feet.wrenches[0].position, atol=1e-6)
        np.testing.assert_allclose(placement.rotation, np.eye(3), atol=1e-9)  # axes as the sole's
    for deltas in ((0.1, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, 0.0, -0.15), (0.05, -0.1, 0.3)):
        q = q0.copy()
        planar = 0.0
        for kind, delta in zip(PITCH_JOINTS, deltas, strict=True):
            jmap = getattr(cfg, kind)
            for name in jmap.names:
                q[model.joints[model.getJointId(name)].idx_q] += delta
            planar += jmap.sign * (np.mean([q[model.joints[model.getJointId(n)].idx_q] for n in jmap.names])
                                   - jmap.offset)
        assert planar == pytest.approx(-sum(deltas), abs=1e-12)
        assert pitch_at(q) == pytest.approx(planar, abs=1e-6), deltas


# ----------------------------------------------------------------------------- bad bags: one line each
def one_line(excinfo, kind=DatasetError) -> str:
    message = str(excinfo.value)
    assert isinstance(excinfo.value, kind) and isinstance(excinfo.value, FalldetError)
    assert "\n" not in message
    return message


def test_each_bad_bag_gives_its_one_line(data, compose_config, tmp_path) -> None:
    cfg = ros_map(compose_config)
    feet = data["feet"]
    tid = int(data["trajectories"]["trajectory_id"].iloc[0])
    log = samples_to_logs(data["samples"][data["samples"]["trajectory_id"] == tid], "realistic")
    # a missing topic: the bag's topics listed
    other = ros_map(compose_config, "falldet", "ros.feet.toe=[{topic: /foot/toe/wrench}]")
    write_bag(tmp_path / "missing", log, other, storage="mcap", foot_points=feet)
    with pytest.raises(DatasetError) as excinfo:
        read([tmp_path / "missing"], cfg, feet)
    message = one_line(excinfo)
    assert "bag missing: no topic /foot/toe/force (ros.feet.toe[0].topic, ros=falldet)" in message
    assert "the bag has topics ['/foot/heel/force', '/foot/toe/wrench', '/imu/torso', '/joint_states']" in message
    # a joint name no JointState carries: the names present listed
    knee = ros_map(compose_config, "falldet", "ros.knee.names=[knee_pitch]")
    good = write_bag(tmp_path / "good", log, cfg, storage="sqlite3", foot_points=feet)
    with pytest.raises(DatasetError) as excinfo:
        read([good], knee, feet)
    assert "topic /joint_states: no joint ['knee_pitch'] in its JointState messages" in one_line(excinfo)
    assert "they name ['ankle', 'knee', 'hip']" in str(excinfo.value)
    # an unsupported message type on a mapped topic
    types = typestore().types
    vec3 = [(int(n), types["geometry_msgs/msg/Vector3Stamped"](header=header(int(n)), vector=vec(0, 0, 0)))
            for n in np.arange(1, 200) * 30_000_000]
    write_messages(tmp_path / "typed", {"/imu/torso": ("geometry_msgs/msg/Vector3Stamped", vec3)})
    with pytest.raises(DatasetError) as excinfo:
        read([tmp_path / "typed"], cfg, feet)
    assert ("topic /imu/torso carries geometry_msgs/msg/Vector3Stamped, a message type the map cannot read there "
            f"(ros.imu.topic must be a {IMU_TYPE} topic)") in one_line(excinfo)
    # stamps going backwards (the IMU's 40th message stamped before the 39th)
    back = log.copy()
    back.loc[back.index[40], "t"] = back["t"].iloc[38] - 0.001
    backwards = tmp_path / "backwards"
    with pytest.raises(DatasetError):  # write_bag refuses it: times must increase
        write_bag(backwards, back, cfg, storage="mcap", foot_points=feet)
    def earlier(msgtype: str, k: int, msg) -> bool:
        if msgtype == IMU_TYPE and k == 40:
            msg.header.stamp.nanosec -= 45_000_000
            return True
        return False

    rewrite(good, backwards, earlier)
    with pytest.raises(DatasetError) as excinfo:
        read([backwards], cfg, feet)
    assert ("bag backwards, topic /imu/torso, message 40: header stamps go backwards (1185000000 ns after "
            "1200000000 ns)") in one_line(excinfo)
    # an IMU without an orientation estimate (REP 145)
    def no_orientation(msgtype: str, k: int, msg) -> bool:
        if msgtype == IMU_TYPE and k == 5:
            msg.orientation_covariance = np.r_[-1.0, np.zeros(8)]
            return True
        return False

    rewrite(good, tmp_path / "blind", no_orientation)
    with pytest.raises(DatasetError) as excinfo:
        read([tmp_path / "blind"], cfg, feet)
    assert "topic /imu/torso, message 5: has no orientation (orientation_covariance[0] = -1)" in one_line(excinfo)
    # shorter than one window after the transient cut
    write_bag(tmp_path / "short", log[log["t"] < 2.2], cfg, storage="mcap", foot_points=feet)
    with pytest.raises(DatasetError) as excinfo:
        read([tmp_path / "short"], cfg, feet)
    message = one_line(excinfo)
    assert "bag short is shorter than one window" in message
    assert "7 samples at the model's period 0.03 s from t = 2 s" in message
    assert "fewer than n_window=10 (0.3 s)" in message
    # a map that names no IMU: refused when it is built (RosMapConfig.check), and by read_bags (check_all)
    with pytest.raises(ConfigError) as excinfo:
        ros_map(compose_config, "falldet", "ros.imu.topic=")
    assert one_line(excinfo, ConfigError).startswith("ros=falldet names no IMU (ros.imu.topic)")
    no_imu = ros_map(compose_config)
    no_imu.imu.topic = ""
    with pytest.raises(ConfigError) as excinfo:
        read([good], no_imu, feet)
    assert one_line(excinfo, ConfigError).startswith("ros=falldet names no IMU (ros.imu.topic)")
    # bags and tables in one folder
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (tmp_path / "good").rename(mixed / "good")
    log.to_parquet(mixed / "log.parquet")
    with pytest.raises(DatasetError) as excinfo:
        bag_paths(mixed)
    assert "holds both ROS 2 bags (good, ...) and log tables (log.parquet, ...)" in one_line(excinfo)


# ----------------------------------------------------------------------------- the CLI, end to end (slow)
#: A realistic training run small enough to be quick, with falls and safe trajectories in its test folds.
TRAIN = ("+experiment=abrupt", "sensors=realistic", "dataset.n_per_fault=10", "dataset.chunk_size=10",
         "dataset.t_final=6.0", "eval.n_folds=2", "eval.tlt_step=0.3", "parallel.n_jobs=1", "detectors=[svm]")


@pytest.mark.slow
def test_detect_on_exported_bags_declares_as_on_parquet_logs(tmp_path, monkeypatch, capsys) -> None:
    """The CLI: train, ``+experiment=export`` in both storages and ``+experiment=logs``; ``+experiment=detect`` on
    each gives the same t_declare for every trajectory and the same scores; a bad bag is one line, exit 2."""
    datasets = tmp_path / "datasets"
    result = run_app(tmp_path, *TRAIN, f"dataset.root={datasets}", f"hydra.run.dir={tmp_path / 'run'}")
    assert result.returncode == 0, result.stderr[-3000:]
    data = TRAIN[1:5]
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=logs", *data, f"dataset.root={datasets}",
                              f"hydra.run.dir={tmp_path / 'logs'}")
    assert status == 0, err
    outputs = {}
    for name, logs in (("parquet", tmp_path / "logs" / "logs"), ("sqlite3", None), ("mcap", None)):
        if logs is None:
            status, out, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=export", *data,
                                        f"dataset.root={datasets}", f"export.storage={name}",
                                        f"hydra.run.dir={tmp_path / name}")
            assert status == 0 and f"bags: {(tmp_path / name / 'bags').resolve()}" in out, err
            logs = tmp_path / name / "bags"
        status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=detect", f"detect.logs={logs}",
                                  f"detect.model={tmp_path / 'run'}", f"hydra.run.dir={tmp_path / ('d' + name)}")
        assert status == 0, err
        outputs[name] = (pd.read_parquet(tmp_path / f"d{name}" / "predictions.parquet").set_index("trajectory_id"),
                         strict_json(tmp_path / f"d{name}" / "results.json"))
    reference, scores = outputs["parquet"]
    assert reference["outcome"].eq("TP").any() and reference["t_declare"].notna().sum() > 0
    for name in ("sqlite3", "mcap"):
        predictions, results = outputs[name]
        np.testing.assert_array_equal(predictions.loc[reference.index, "t_declare"], reference["t_declare"])
        assert results["metrics"] == scores["metrics"] and results["n_samples"] == scores["n_samples"]
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=detect",
                              f"detect.logs={tmp_path / 'mcap' / 'bags'}", f"detect.model={tmp_path / 'run'}",
                              "ros.knee.names=[knee_pitch]", f"hydra.run.dir={tmp_path / 'bad'}")
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and "no joint ['knee_pitch']" in lines[0], err
    assert not (tmp_path / "bad" / "results.json").exists()


def test_equal_stamps_repeat_and_short_joint_states_are_one_line(data, compose_config, tmp_path) -> None:
    """Issue 26: equal stamps read "repeat" (not "go backwards"); a JointState with fewer positions than names is
    one line naming bag, topic and message (was an IndexError)."""
    cfg = ros_map(compose_config)
    tid = int(data["trajectories"]["trajectory_id"].iloc[0])
    log = samples_to_logs(data["samples"][data["samples"]["trajectory_id"] == tid], "realistic")
    good = write_bag(tmp_path / "good", log, cfg, storage="mcap", foot_points=data["feet"])

    def refusal(name: str, msgtype: str, k: int, edit) -> str:
        """The one-line error of reading the good bag with message ``k`` of ``msgtype`` edited by ``edit``."""
        def change(kind: str, index: int, msg) -> bool:
            if kind == msgtype and index == k:
                edit(msg)
                return True
            return False

        with pytest.raises(DatasetError) as excinfo:
            read([rewrite(good, tmp_path / name, change)], cfg, data["feet"])
        return one_line(excinfo)

    def repeat_stamp(msg) -> None:
        msg.header.stamp.nanosec -= 30_000_000

    def drop_positions(msg) -> None:
        msg.position = msg.position[:2]

    assert refusal("repeat", IMU_TYPE, 40, repeat_stamp) == (
        "bag repeat, topic /imu/torso, message 40: header stamps repeat the one before "
        "(1200000000 ns after 1200000000 ns); a topic's stamps must strictly increase")
    assert refusal("short", JOINT_STATE_TYPE, 5, drop_positions) == (
        "bag short, topic /joint_states, message 5: a JointState with 2 positions for 3 "
        "joint names ['ankle', 'knee', 'hip']; it needs one position per name")


def test_bags_without_distinct_numbers_warn_and_refuse_outcomes(data, compose_config, tmp_path, caplog) -> None:
    """Issue 26: ids by name order are said (a warning naming the rule), and refused with an outcomes table."""
    cfg = ros_map(compose_config)
    tid = int(data["trajectories"]["trajectory_id"].iloc[0])
    log = samples_to_logs(data["samples"][data["samples"]["trajectory_id"] == tid], "realistic")
    folder = tmp_path / "bags"
    folder.mkdir()
    bags = [write_bag(folder / name, log, cfg, storage="mcap", foot_points=data["feet"]) for name in ("run_b", "walk")]
    with caplog.at_level("WARNING", logger="falldet.logs.ros.discover"):
        logs = read(bags, cfg, data["feet"])
    assert logs.trajectory_ids.tolist() == [0, 1]
    assert ("bags ['run_b', 'walk'] carry no number at the end of their names: the 2 bags get trajectory ids by "
            "name order (0 = run_b ... 1 = walk)") in caplog.text
    outcomes_of(data["trajectories"]).assign(trajectory_id=[0, 1, 2, 3]).to_parquet(folder / "outcomes.parquet")
    with pytest.raises(DatasetError) as excinfo:
        read(bags, cfg, data["feet"])
    assert one_line(excinfo) == (f"bags ['run_b', 'walk'] carry no number at the end of their names, so the rows of "
                                 f"the outcomes table {folder / 'outcomes.parquet'} cannot be matched to them: name "
                                 "each bag after its trajectory id (trajectory_00012 for trajectory 12)")
    twins = [write_bag(tmp_path / name, log, cfg, storage="mcap", foot_points=data["feet"]) for name in ("a_1", "b_1")]
    with pytest.raises(DatasetError, match=r"bags \['a_1', 'b_1'\] end with the same number"):
        read(twins, cfg, data["feet"], outcomes=folder / "outcomes.parquet")
