"""A kinematic topic map's names against its robot's URDF (docs/logs.md, "Whole robots"), before any bag is read.

:meth:`~falldet.logs.ros.topic_map.RosMapConfig.check` checks a map's own keys; this checks what only the URDF
knows: the IMU's link is a frame connected to the base, each foot's sensor frame moves with that foot and the
JointState topics' joint patterns match joints of the URDF.
Each problem is one line (ConfigError) naming the key.
"""

from __future__ import annotations

from fnmatch import fnmatch

from falldet.errors import ConfigError
from falldet.logs.kinematics import RobotKinematics
from falldet.logs.ros.topic_map import RosMapConfig


def check_map_names(cfg: RosMapConfig, kin: RobotKinematics) -> None:
    """Every URDF name of a map read through ``kin``'s robot (module doc)."""
    label = f"ros={cfg.name}"
    kin.check_imu(cfg.imu.link, None, f"{label}, ros.imu.link")
    kin.check_wrench_frames([s.frame for s in cfg.feet.wrenches], f"{label}, ros.feet.wrenches")
    joints = kin.joint_names()
    for i, topic in enumerate(cfg.joint_topics):
        for pattern in topic.joints:
            if not any(fnmatch(j, pattern) for j in joints):
                raise ConfigError(f"{label}, ros.joint_topics[{i}].joints: '{pattern}' matches no joint of "
                                  f"{kin.source}")


def topic_joints(cfg: RosMapConfig, joints: list[str]) -> dict[str, list[str]]:
    """Which of ``joints`` each JointState topic of the map carries (what export writes): each joint on the first
    topic whose patterns match it; a ConfigError for a joint no topic's patterns match."""
    topics = cfg.joint_topics
    if not topics:
        return {cfg.joint_states: list(joints)}
    out: dict[str, list[str]] = {t.topic: [] for t in topics}
    for joint in joints:
        topic = next((t.topic for t in topics if any(fnmatch(joint, p) for p in t.joints)), None)
        if topic is None:
            raise ConfigError(f"ros={cfg.name}: joint {joint} matches no pattern of ros.joint_topics, so no topic "
                              "would carry it")
        out[topic].append(joint)
    return out


__all__ = ["check_map_names", "topic_joints"]
