"""rosbags (the ``falldet[ros]`` extra), imported only when a bag is read or written: its rosbag2 container
module (Reader, Writer) and its ROS 2 typestore (the message classes and their CDR), no ROS installation.

Imported lazily so the CLI, the topic map and log tables work without rosbags installed; a missing rosbags is one
ConfigError saying how to install it.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from falldet.errors import ConfigError


def rosbag2_module() -> Any:
    """``rosbags.rosbag2`` (its Reader and Writer); a ConfigError naming the extra when rosbags is missing."""
    try:
        import rosbags.rosbag2 as rosbag2
    except ImportError:
        raise ConfigError("reading or writing ROS 2 bags needs the rosbags package: pip install 'falldet[ros]'"
                          ) from None
    return rosbag2


@cache
def typestore() -> Any:
    """rosbags' ROS 2 typestore (Humble: JointState, Imu and WrenchStamped are the same in every ROS 2 release)."""
    rosbag2_module()
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


__all__ = ["rosbag2_module", "typestore"]
