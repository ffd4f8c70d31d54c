"""The topic map's checks (falldet/logs/ros/topic_map.py, ``RosMapConfig.check``): no rosbags needed.

A bad map is refused when it is built (``OmegaConf.to_object`` of ``ros=NAME`` with overrides) and by
``check_all`` at the entry points (a map edited after it was built), with one line naming the key; the schema's
placeholder ``RosMapConfig()`` builds (Hydra's ConfigStore and ``RunConfig()`` make one) and is refused by
``check_all`` like any map that names nothing.
"""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from falldet.checks import check_all
from falldet.errors import ConfigError
from falldet.experiments.app.config import RunConfig
from falldet.logs.ros.topic_map import RosMapConfig


def test_the_placeholder_builds_and_check_all_refuses_it() -> None:
    placeholder = RosMapConfig()
    assert placeholder.is_unset() and RunConfig(job="abrupt").ros.is_unset()
    with pytest.raises(ConfigError, match=r"^ros=<unnamed> names no joint for the planar ankle \(ros.ankle.names\)$"):
        check_all(placeholder)


@pytest.mark.parametrize(("override", "message"), [
    ("ros.imu.topic=", "ros=falldet names no IMU (ros.imu.topic): the torso pitch and its rate come from a "
                       "sensor_msgs/Imu topic"),
    ("ros.knee.names=[]", "ros=falldet names no joint for the planar knee (ros.knee.names)"),
    ("ros.knee.sign=2", "ros.knee.sign must be 1 or -1, got 2.0"),
    ("ros.imu.up=y", "ros.imu.axis=y and ros.imu.up=y are not perpendicular axes"),
    ("ros.imu.axis=w", "ros.imu.axis='w': an axis is one of ['x', 'y', 'z', '-x', '-y', '-z']"),
    ("ros.feet.toe=[]", "ros=falldet names no toe force topic (ros.feet.toe, ros.feet.kind=points)"),
    ("ros.feet.kind=wrench", "ros=falldet names no foot wrench topic (ros.feet.wrenches, ros.feet.kind=wrench)"),
    ("ros.feet.heel=[{topic: /foot/heel/force, sign: 0}]", "ros.feet sensor 0 (/foot/heel/force): sign must be 1 or "
                                                           "-1, got 0.0"),
    ("ros.feet.heel=[{topic: /foot/heel/force, position: [0.1]}]", "ros.feet sensor 0 (/foot/heel/force): position "
                                                                   "is [x, z] in the foot frame (m), got [0.1]"),
    ("ros.imu.topic=/joint_states", "ros=falldet maps topics ['/joint_states'] to more than one signal"),
])
def test_a_bad_map_is_refused_when_built(compose_config, override: str, message: str) -> None:
    with pytest.raises(ConfigError) as excinfo:
        OmegaConf.to_object(compose_config("ros=falldet", override))
    assert str(excinfo.value) == message


def test_a_map_edited_after_it_was_built_is_refused_by_check_all(compose_config) -> None:
    cfg = OmegaConf.to_object(compose_config("ros=talos"))
    check_all(cfg.ros)
    cfg.ros.feet.wrenches[1].topic = cfg.ros.feet.wrenches[0].topic
    with pytest.raises(ConfigError, match=r"^ros=talos maps topics \['/left_ankle_ft'\] to more than one signal$"):
        check_all(cfg.ros)


@pytest.mark.parametrize(("overrides", "message"), [
    (("ros.whole=",), "ros=talos_3d: ros.model=whole reads the topics through a whole robot's URDF: name it "
                      "(ros.whole=talos|g1)"),
    (("ros.imu.link=",), "ros=talos_3d names no IMU topic and link (ros.imu.topic, ros.imu.link): the base's "
                         "orientation comes from a sensor_msgs/Imu topic through its link's chain"),
    (("ros.feet.kind=wrench",), "ros=talos_3d: a map read through the URDF names one force/torque sensor per foot by "
                                "its frame (ros.feet.kind=frames, ros.feet.wrenches: left then right, {topic, frame})"),
    (("ros.feet.wrenches.1.frame=",), "ros=talos_3d: ros.feet.wrenches[1] needs a topic and its URDF frame"),
    (("ros.ankle.names=[leg_left_5_joint]",), "ros=talos_3d: a map read through the URDF takes every joint by its "
                                              "name, and a planar joint from the reduction of ros.whole: leave "
                                              "ros.ankle, knee and hip unset"),
    (("ros.joint_topics=[{topic: /a}, {topic: /a}]",), "ros=talos_3d maps topics ['/a'] to more than one signal"),
])
def test_a_bad_kinematic_map_is_refused_when_built(compose_config, overrides, message) -> None:
    """The kinematic maps' own keys (their URDF names are checked against the URDF by detect and export)."""
    with pytest.raises(ConfigError) as excinfo:
        OmegaConf.to_object(compose_config("ros=talos_3d", *overrides))
    assert str(excinfo.value) == message


def test_the_shipped_kinematic_maps_name_what_their_urdfs_have(compose_config) -> None:
    """talos, talos_3d and g1_3d against their robots' URDFs: the IMU link on the base's chain, a sensor frame on
    each foot, every joint pattern matching a joint, and every URDF joint on one of g1_3d's three topics."""
    from falldet.experiments.runs.pipeline import whole_body
    from falldet.logs.kinematics import RobotKinematics
    from falldet.logs.ros.check_map import check_map_names, topic_joints

    for name in ("talos", "talos_3d", "g1_3d"):
        ros = OmegaConf.to_object(compose_config(f"ros={name}")).ros
        kin = RobotKinematics(whole_body(ros.whole))
        check_map_names(ros, kin)
        kin.check_imu(ros.imu.link, kin.joint_names(), name)
        groups = topic_joints(ros, kin.joint_names())
        assert sorted(j for joints in groups.values() for j in joints) == sorted(kin.joint_names())
    assert [len(j) for j in groups.values()] == [12, 3, 14]  # the G1's legs, waist and arms
