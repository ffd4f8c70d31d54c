"""The ``ros`` group: a topic map from a robot's ROS 2 topics to falldet's measured signals (docs/logs.md).

``ros=NAME`` picks ``conf/ros/NAME.yaml``; :class:`RosMapConfig` fixes its keys and types. A map names

- the ``sensor_msgs/JointState`` topic and, for each planar joint (ankle, knee, hip), the robot's joint
  names that make it: planar angle ``sign * (mean of the named joints' angles - offset)``, rate
  ``sign * mean of their rates`` (a 3D robot's left and right pitch joints: the mean of the two legs, as the
  reduction of :mod:`falldet.robots.reduce.reduction` puts the planar joint at the mean of the two);
- the ``sensor_msgs/Imu`` topic and which of its frame's axes is the robot's pitch axis (pointing to the
  robot's left) and which points up with the torso upright; the torso pitch is the pitch of that frame in
  the world frame of the IMU's orientation (z up), minus ``offset``; its rate the angular velocity about the
  pitch axis;
- the foot force sensors (``geometry_msgs/WrenchStamped``): either heel and toe force topics (``kind: points``,
  each list summed: one entry per foot of a two-footed robot), or one 6-axis wrench per foot at the ankle
  (``kind: wrench``), turned into heel and toe normal and tangential forces by the two-point decomposition
  along the sole, both feet summed.

A **kinematic map** (``whole``: a whole robot's URDF, ``feet.kind: frames``) names topics and URDF frames only:
every joint comes by name from its JointState topics (``joint_topics``), the IMU by its link (``imu.link``), each
foot's sensor by its frame; the URDF says the rest (:mod:`falldet.logs.kinematics`, docs/logs.md "Whole robots").
``model`` says whether the bags become a planar robot's log or a whole robot's, ``stamps`` whether a message's
stamp is when it was published or when its measurement was taken.

Standard library only, like :mod:`falldet.learn.config`: the CLI imports it with the structured config. The
conversions themselves are :mod:`falldet.logs.ros.read`, :mod:`falldet.logs.ros.read_whole` and
:mod:`falldet.logs.ros.write`; a kinematic map's names are checked against its URDF by
:mod:`falldet.logs.ros.check_map`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from falldet.checks import Checked
from falldet.errors import ConfigError

#: The axis names a map may use for a frame's axis: the frame's own x, y, z, or their opposites.
AXES: tuple[str, ...] = ("x", "y", "z", "-x", "-y", "-z")
#: The ROS 2 message types the map's topics must carry.
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
IMU_TYPE = "sensor_msgs/msg/Imu"
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"


class FootSensors(StrEnum):
    """``ros.feet.kind``: how the foot forces are recorded."""

    points = "points"  # heel and toe force topics (force x along the sole, z normal), in the foot frame
    wrench = "wrench"  # one 6-axis force/torque sensor per foot at the ankle (two-point decomposition)
    frames = "frames"  # one 6-axis sensor per foot named by its URDF frame (read through the robot's kinematics)


class MapModel(StrEnum):
    """``ros.model``: what the map's bags become."""

    planar = "planar"  # the planar signals of a planar robot (a reduced robot's, through its whole URDF with ``whole``)
    whole = "whole"  # a whole robot's 3D log (every joint, the IMU by its link, the feet by frame): robot.model=whole


class Stamps(StrEnum):
    """``ros.stamps``: what a message's header stamp is."""

    publication = "publication"  # when the measurement was published (falldet's planar bags, a delayed driver)
    acquisition = "acquisition"  # when it was taken: the model's sensors.delay is added (docs/logs.md, "Time")


class TimeOrigin(StrEnum):
    """``ros.time_origin``: where a bag's ``t = 0`` is."""

    first = "first"  # the earliest header stamp of the map's topics (a robot's wall-clock stamps)
    zero = "zero"  # the stamps themselves (a simulation clock from 0, as falldet's own bags)


@dataclass
class JointTopic:
    """One ``sensor_msgs/JointState`` topic of a robot publishing its joints apart (legs, arms, torso)."""

    topic: str = ""
    #: the joints ``+experiment=export`` writes on it (fnmatch patterns of URDF joint names); reading takes every
    #: joint of every topic by the names its messages carry
    joints: list[str] = field(default_factory=lambda: ["*"])


@dataclass
class JointMap:
    """One planar joint: ``sign * (mean of the named joints' angles - offset)`` (rad), rate ``sign * mean rate``."""

    names: list[str] = field(default_factory=list)  # the robot's joint names (JointState.name) that make it
    sign: float = 1.0  # +1 or -1: a 3D chain runs pelvis -> foot, the planar one foot -> torso (see docs)
    offset: float = 0.0  # rad, in the robot's own angles: the angle (mean) that is the planar joint's 0


@dataclass
class ImuMap:
    """The torso IMU: ``pitch = pitch of the (axis, up) frame in the IMU's world - offset`` (rad)."""

    topic: str = ""
    axis: str = "y"  # the IMU frame's axis pointing to the robot's left: a positive turn about it leans forward
    up: str = "z"  # the IMU frame's axis pointing up when the torso is upright
    offset: float = 0.0  # rad: the pitch the IMU reads when the planar torso angle is 0 (its mounting)
    link: str = ""  # kinematic maps (``whole``): the IMU's URDF link; axis, up and offset are then the URDF's


@dataclass
class ForceSensorMap:
    """One force sensor topic (``geometry_msgs/WrenchStamped``) and how its frame lies in the foot frame."""

    topic: str = ""
    forward: str = "x"  # the sensor frame's axis along the sole, towards the toe
    up: str = "z"  # the sensor frame's axis normal to the sole, out of the ground
    sign: float = 1.0  # +1: the reading is the ground's wrench on the foot; -1: the sensor reports the opposite
    #: kind wrench: the sensor frame's origin in the foot frame (x along the sole from the foot frame's origin,
    #: z above the sole), m; the wrench's moment is about that point
    position: list[float] = field(default_factory=lambda: [0.0, 0.0])
    #: kind frames: the sensor's URDF frame (on a foot); the reading is the floor's wrench on the foot in that
    #: frame's axes about its origin, so forward, up, sign and position are the URDF's
    frame: str = ""


@dataclass
class FeetMap:
    """The foot force sensors: heel and toe topics (each list summed), or one wrench per foot."""

    kind: FootSensors = FootSensors.points
    heel: list[ForceSensorMap] = field(default_factory=list)
    toe: list[ForceSensorMap] = field(default_factory=list)
    wrenches: list[ForceSensorMap] = field(default_factory=list)


@dataclass
class RosMapConfig(Checked):
    """``ros.*`` (group ``ros=NAME``, conf/ros/NAME.yaml): the topic map of ROS 2 bags (docs/logs.md)."""

    name: str = ""  # the map's name (its file's)
    robot: str = ""  # the planar robot the map is for (a packaged robot's name): the logs' robot; "": any
    time_origin: TimeOrigin = TimeOrigin.first
    stamps: Stamps = Stamps.publication
    model: MapModel = MapModel.planar
    #: the whole robot (``talos``, ``g1``) whose URDF the topics are read through: joints by name, the IMU through its
    #: link's chain, the feet by frame (``feet.kind=frames``); "": a planar robot's topics, read by axes and offsets
    whole: str = ""
    joint_states: str = "/joint_states"  # the sensor_msgs/JointState topic
    joint_topics: list[JointTopic] = field(default_factory=list)  # several JointState topics (replace joint_states)
    #: true: the JointState velocities are the joint rates (when every message has them); false: left out, and
    #: computed from the encoders held at the model's period as the Sensors block does (what the model learnt)
    velocities: bool = True
    ankle: JointMap = field(default_factory=JointMap)
    knee: JointMap = field(default_factory=JointMap)
    hip: JointMap = field(default_factory=JointMap)
    imu: ImuMap = field(default_factory=ImuMap)
    feet: FeetMap = field(default_factory=FeetMap)

    def joint_state_topics(self) -> list[str]:
        """The JointState topics: ``joint_topics``' when given, else ``joint_states``."""
        return [t.topic for t in self.joint_topics] if self.joint_topics else [self.joint_states]

    @property
    def kinematic(self) -> bool:
        """The map reads its topics through a whole robot's URDF (``whole``)."""
        return bool(self.whole)

    def joint_maps(self) -> dict[str, JointMap]:
        """The planar joints' maps, in falldet's order (ankle, knee, hip)."""
        return {"ankle": self.ankle, "knee": self.knee, "hip": self.hip}

    def force_sensors(self) -> list[ForceSensorMap]:
        """The force topics of the map's kind of foot sensors."""
        f = self.feet
        return [*f.heel, *f.toe] if f.kind == FootSensors.points else list(f.wrenches)

    def __post_init__(self) -> None:
        """Checked at construction, except the unset placeholder ``RosMapConfig()`` (the schema's default, which
        ``ros=NAME`` replaces; Hydra's ConfigStore builds it): :func:`~falldet.checks.check_all` checks even that."""
        if not self.is_unset():
            self.check()

    def is_unset(self) -> bool:
        """True for a map that names nothing (no name, joint, IMU or force topic): the placeholder default."""
        f = self.feet
        return not (self.name or any(m.names for m in self.joint_maps().values()) or self.imu.topic or f.heel
                    or f.toe or f.wrenches or self.whole)

    def check(self) -> None:
        """Every check of a topic map, before any bag is read (ConfigError naming the key: one line)."""
        label = f"ros={self.name or '<unnamed>'}"
        if not all(self.joint_state_topics()):
            raise ConfigError(f"{label} names no JointState topic (ros.joint_states, ros.joint_topics)")
        if self.kinematic or self.model == MapModel.whole:
            self._check_kinematic(label)
        else:
            self._check_planar(label)
        topics = [*self.joint_state_topics(), self.imu.topic, *(s.topic for s in self.force_sensors())]
        repeated = sorted({t for t in topics if topics.count(t) > 1})
        if repeated:
            raise ConfigError(f"{label} maps topics {repeated} to more than one signal")

    def _check_kinematic(self, label: str) -> None:
        """A map read through a whole URDF: the robot, the IMU's link, one frame per foot; no hand-written axes (the
        URDF's names are checked against it by :class:`falldet.logs.kinematics.RobotKinematics`)."""
        if not self.whole:
            raise ConfigError(f"{label}: ros.model=whole reads the topics through a whole robot's URDF: name it "
                              "(ros.whole=talos|g1)")
        if not self.imu.topic or not self.imu.link:
            raise ConfigError(f"{label} names no IMU topic and link (ros.imu.topic, ros.imu.link): the base's "
                              "orientation comes from a sensor_msgs/Imu topic through its link's chain")
        if self.feet.kind != FootSensors.frames or len(self.feet.wrenches) != 2:
            raise ConfigError(f"{label}: a map read through the URDF names one force/torque sensor per foot by its "
                              "frame (ros.feet.kind=frames, ros.feet.wrenches: left then right, {topic, frame})")
        for i, sensor in enumerate(self.feet.wrenches):
            if not sensor.topic or not sensor.frame:
                raise ConfigError(f"{label}: ros.feet.wrenches[{i}] needs a topic and its URDF frame")
        if any(m.names for m in self.joint_maps().values()):
            raise ConfigError(f"{label}: a map read through the URDF takes every joint by its name, and a planar "
                              "joint from the reduction of ros.whole: leave ros.ankle, knee and hip unset")

    def _check_planar(self, label: str) -> None:
        """A planar robot's map: the planar joints' names, signs and offsets, the IMU's axes, the force sensors."""
        for joint, jmap in self.joint_maps().items():
            if not jmap.names:
                raise ConfigError(f"{label} names no joint for the planar {joint} (ros.{joint}.names)")
            if jmap.sign not in (1.0, -1.0):
                raise ConfigError(f"ros.{joint}.sign must be 1 or -1, got {jmap.sign}")
        if not self.imu.topic:
            raise ConfigError(f"{label} names no IMU (ros.imu.topic): the torso pitch and its rate come from a "
                              "sensor_msgs/Imu topic")
        _check_frame(self.imu.axis, self.imu.up, "ros.imu", ("axis", "up"))
        feet = self.feet
        if feet.kind == FootSensors.frames:
            raise ConfigError(f"{label}: ros.feet.kind=frames reads the sensors through a whole robot's URDF: name "
                              "it (ros.whole=talos|g1)")
        if feet.kind == FootSensors.points:
            for point in ("heel", "toe"):
                if not getattr(feet, point):
                    raise ConfigError(f"{label} names no {point} force topic (ros.feet.{point}, ros.feet.kind=points)")
        elif not feet.wrenches:
            raise ConfigError(f"{label} names no foot wrench topic (ros.feet.wrenches, ros.feet.kind=wrench)")
        for i, sensor in enumerate(self.force_sensors()):
            key = f"ros.feet sensor {i} ({sensor.topic or 'no topic'})"
            if not sensor.topic:
                raise ConfigError(f"{key}: no topic")
            _check_frame(sensor.forward, sensor.up, key, ("forward", "up"))
            if sensor.sign not in (1.0, -1.0):
                raise ConfigError(f"{key}: sign must be 1 or -1, got {sensor.sign}")
            if len(sensor.position) != 2:
                raise ConfigError(f"{key}: position is [x, z] in the foot frame (m), got {list(sensor.position)}")


def axis_vector(name: str, key: str) -> tuple[float, float, float]:
    """``"x"`` -> (1, 0, 0), ``"-z"`` -> (0, 0, -1); a ConfigError naming ``key`` for anything else."""
    if name not in AXES:
        raise ConfigError(f"{key}={name!r}: an axis is one of {list(AXES)}")
    vector = [0.0, 0.0, 0.0]
    vector["xyz".index(name[-1])] = -1.0 if name.startswith("-") else 1.0
    return vector[0], vector[1], vector[2]


def _check_frame(first: str, second: str, key: str, names: tuple[str, str]) -> None:
    """Two axis names of one frame that are valid and perpendicular (a ConfigError naming both keys)."""
    a, b = axis_vector(first, f"{key}.{names[0]}"), axis_vector(second, f"{key}.{names[1]}")
    if any(x * y for x, y in zip(a, b, strict=True)):
        raise ConfigError(f"{key}.{names[0]}={first} and {key}.{names[1]}={second} are not perpendicular axes")


__all__ = [
    "AXES",
    "IMU_TYPE",
    "JOINT_STATE_TYPE",
    "WRENCH_TYPE",
    "FeetMap",
    "FootSensors",
    "ForceSensorMap",
    "ImuMap",
    "JointMap",
    "JointTopic",
    "MapModel",
    "RosMapConfig",
    "Stamps",
    "TimeOrigin",
    "axis_vector",
]
