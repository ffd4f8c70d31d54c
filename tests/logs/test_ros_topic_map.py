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
