"""Reading a ROS 2 bag: 10 s of 1 kHz joint states (Talos's 32 joint names), a 1 kHz IMU and two 1 kHz ankle wrenches,
through the talos_axes topic map (Talos's topics read by axes and offsets), against the issue's 1 s.

Writes the bag once per storage (sqlite3, MCAP) with rosbags' writer (the stamps of each topic offset and jittered,
as separate drivers stamp them), then times ``falldet.logs.ros.read.read_bags`` on it (read, decode, check, merge,
combine the legs, IMU pitch, wrench decomposition) ``--repeats`` times and prints the median and the best, beside
the two parts it is made of: rosbags' iteration over the raw messages alone, and the typestore's per-message
decoding of the same messages (what reading costs without the fixed-layout numpy decoding).

    python benchmarks/bench_bags.py [--seconds 10] [--rate 1000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from falldet import CONF_DIR
from falldet.experiments.app.config import register_configs
from falldet.logs.ros.frames import pitch_to_quaternion
from falldet.logs.ros.read import read_bags, read_raw
from falldet.logs.ros.rosbags_lib import typestore
from falldet.logs.ros.topic_map import IMU_TYPE, JOINT_STATE_TYPE, WRENCH_TYPE
from falldet.robots.model import Robot
from falldet.robots.packaged import packaged_urdf

#: Talos's actuated joints besides the leg pitch joints the map reads (torso, arms, grippers, head, hip yaw / roll,
#: ankle roll): a JointState of the whole robot, as its driver publishes it.
OTHER_JOINTS = ["torso_1_joint", "torso_2_joint", "head_1_joint", "head_2_joint",
                *(f"arm_{side}_{i}_joint" for side in ("left", "right") for i in range(1, 8)),
                "gripper_left_joint", "gripper_right_joint",
                *(f"leg_{side}_{i}_joint" for side in ("left", "right") for i in (1, 2, 6))]


def write_bag(path: Path, cfg, seconds: float, rate: float, storage: str) -> int:
    """A synthetic standing sway bag with the map's topics; returns the number of messages."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = typestore()
    types = ts.types
    header, stamp_t, vec = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"], \
        types["geometry_msgs/msg/Vector3"]
    rng = np.random.default_rng(0)
    n = int(round(seconds * rate))
    base = 1_734_567_890_000_000_000  # a wall clock's stamps (ns)
    period_ns = int(round(1e9 / rate))

    def stamps(offset_ns: int) -> np.ndarray:
        return base + offset_ns + np.arange(n, dtype=np.int64) * period_ns + rng.integers(0, 50_000, n)

    legs = [*cfg.ankle.names, *cfg.knee.names, *cfg.hip.names]
    names = [*legs, *OTHER_JOINTS]
    sway = 0.02 * np.sin(2 * np.pi * 0.5 * np.arange(n) / rate)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    count = 0
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        c_js = writer.add_connection(cfg.joint_states, JOINT_STATE_TYPE, typestore=ts)
        c_imu = writer.add_connection(cfg.imu.topic, IMU_TYPE, typestore=ts)
        c_ft = [writer.add_connection(s.topic, WRENCH_TYPE, typestore=ts) for s in cfg.feet.wrenches]
        js_t, imu_t, ws_t = types[JOINT_STATE_TYPE], types[IMU_TYPE], types[WRENCH_TYPE]
        quats = pitch_to_quaternion(sway + cfg.imu.offset, cfg.imu.axis, cfg.imu.up)
        q_t, w_t = types["geometry_msgs/msg/Quaternion"], types["geometry_msgs/msg/Wrench"]
        messages = []
        for k, ns in enumerate(stamps(0).tolist()):
            position = np.zeros(len(names))
            for joint, jmap in cfg.joint_maps().items():
                for name in jmap.names:
                    position[names.index(name)] = jmap.offset + (sway[k] if joint == "ankle" else 0.0) / jmap.sign
            msg = js_t(header=header(stamp=stamp_t(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""), name=names,
                       position=position, velocity=np.zeros(len(names)), effort=np.zeros(len(names)))
            messages.append((c_js, ns, ts.serialize_cdr(msg, JOINT_STATE_TYPE)))
        zeros9 = np.zeros(9)
        for k, ns in enumerate(stamps(300_000).tolist()):
            x, y, z, w = quats[k]
            msg = imu_t(header=header(stamp=stamp_t(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="imu_link"),
                        orientation=q_t(x=x, y=y, z=z, w=w), orientation_covariance=zeros9,
                        angular_velocity=vec(x=0.0, y=0.0, z=0.0), angular_velocity_covariance=zeros9,
                        linear_acceleration=vec(x=0.0, y=0.0, z=9.81), linear_acceleration_covariance=zeros9)
            messages.append((c_imu, ns, ts.serialize_cdr(msg, IMU_TYPE)))
        for i, conn in enumerate(c_ft):
            for ns in stamps(600_000 + 100_000 * i).tolist():
                msg = ws_t(header=header(stamp=stamp_t(sec=ns // 10**9, nanosec=ns % 10**9),
                                         frame_id=f"leg_{'left' if i == 0 else 'right'}_6_link"),
                           wrench=w_t(force=vec(x=rng.normal(), y=0.0, z=450.0 + rng.normal()),
                                      torque=vec(x=0.0, y=rng.normal(), z=0.0)))
                messages.append((conn, ns, ts.serialize_cdr(msg, WRENCH_TYPE)))
        for conn, ns, raw in sorted(messages, key=lambda m: m[1]):  # in receive order, as a recorder writes
            writer.write(conn, ns, raw)
            count += 1
    return count


def per_message_decoding(bag: Path, cfg) -> float:
    """Seconds to decode every mapped message with the typestore, one by one (after reading them)."""
    raws = read_raw(bag, cfg)
    ts = typestore()
    kinds = {cfg.joint_states: JOINT_STATE_TYPE, cfg.imu.topic: IMU_TYPE,
             **{s.topic: WRENCH_TYPE for s in cfg.feet.wrenches}}
    start = time.perf_counter()
    for topic, messages in raws.items():
        for raw in messages:
            ts.deserialize_cdr(raw, kinds[topic])
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = OmegaConf.to_object(compose("config", overrides=["ros=talos_axes"])).ros
    heel, toe = Robot.from_urdf(packaged_urdf("talos")).foot_points()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for storage in ("sqlite3", "mcap"):
            bag = Path(tmp) / f"talos_{storage}"
            n = write_bag(bag, cfg, args.seconds, args.rate, storage)
            size = sum(p.stat().st_size for p in bag.iterdir()) / 1e6
            reads, raw_reads, decodes = [], [], []
            for _ in range(args.repeats):
                start = time.perf_counter()
                logs = read_bags([bag], cfg, foot_points=(float(heel[0]), float(toe[0])), period=0.03, n_window=10,
                                 t_start=2.0)
                reads.append(time.perf_counter() - start)
                start = time.perf_counter()
                read_raw(bag, cfg)
                raw_reads.append(time.perf_counter() - start)
                decodes.append(per_message_decoding(bag, cfg))
            rows.append((storage, n, size, len(logs.samples), statistics.median(reads), min(reads),
                         statistics.median(raw_reads), statistics.median(decodes)))
    print(f"{args.seconds:g} s bag: JointState ({len(OTHER_JOINTS) + 6} joints), Imu, 2 x WrenchStamped, each at "
          f"{args.rate:g} Hz; median of {args.repeats}")
    print(f"{'storage':<9}{'messages':>10}{'MB':>7}{'log rows':>10}{'read_bags s':>13}{'best s':>9}"
          f"{'raw iteration s':>17}{'per-message decode s':>22}")
    for storage, n, size, n_rows, median, best, raw, decode in rows:
        print(f"{storage:<9}{n:>10}{size:>7.1f}{n_rows:>10}{median:>13.3f}{best:>9.3f}{raw:>17.3f}{decode:>22.3f}")


if __name__ == "__main__":
    main()
