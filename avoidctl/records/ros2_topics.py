"""The ROS 2 messages of a frame: the topics that a run publishes with ``--ros2`` and an
MCAP file of a log carries, their ros2msg definitions, and the one mapping from a frame to
its messages, so that a recording and a live run have the same names, types and values.

The layouts are a ROS 2 release's (``Distro``): sensor_msgs/Range gained ``float32
variance`` in Iron (ros2/common_interfaces#181, in its 5.0.0 tag, Iron's first): an Iron
or Jazzy node does not read a Humble node's Range (4 bytes short), and a Humble node need
not read theirs.

A Range follows Range.msg and REP 117 both ways: nobody there is ``+Inf``, a hand closer
than the sensor measures is ``min_range`` (``-Inf`` read in), and a frame without a
reading publishes no Range at all (what was held is the step's, not a measurement).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any

from avoidctl.errors import InputError, Problem
from avoidctl.records import ros2_names as names
from avoidctl.records.ros2_names import DEFAULT_NODE

_RULE = "=" * 80
_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_DEPENDS = {"std_msgs/Header": _HEADER, "builtin_interfaces/Time": _TIME}


def _with_header(text: str) -> str:
    """A definition that has a Header, with the definitions it uses after it."""
    return text + "".join(f"{_RULE}\nMSG: {name}\n{body}" for name, body in _DEPENDS.items())


@dataclass(frozen=True, slots=True)
class Topic:
    name: str  # the ROS 2 name
    type: str  # the ROS 2 type, as ros2 bag and Foxglove name it
    definition: str  # its ros2msg text


_RANGE = (
    "uint8 ULTRASOUND=0\nuint8 INFRARED=1\nstd_msgs/Header header\nuint8 radiation_type\n"
    "float32 field_of_view\nfloat32 min_range\nfloat32 max_range\nfloat32 range\n"
)
RANGE = Topic(
    "/avoidctl/range", "sensor_msgs/msg/Range", _with_header(_RANGE + "float32 variance\n")
)
RANGE_WITHOUT_VARIANCE = Topic(RANGE.name, RANGE.type, _with_header(_RANGE))  # Humble's
DISLIKE = Topic("/avoidctl/dislike", "std_msgs/msg/Float64", "float64 data\n")
MOMENTARY = Topic("/avoidctl/momentary", "std_msgs/msg/Float64", "float64 data\n")
PHASE = Topic("/avoidctl/phase", "std_msgs/msg/String", "string data\n")
EVENTS = Topic("/avoidctl/events", "std_msgs/msg/String", "string data\n")  # JSON, one an event
JOINT_TARGETS = Topic(
    "/avoidctl/joint_targets",
    "sensor_msgs/msg/JointState",
    _with_header(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\n"
    ),
)


@dataclass(frozen=True, slots=True)
class Distro:
    """A ROS 2 release, as far as the messages avoidctl reads and writes differ between
    releases: a run and an export use the layouts of the peers' release."""

    name: str
    range_variance: bool  # sensor_msgs/Range has ``variance`` (Iron and later)
    qos_words: bool = True  # rosbag2 writes QoS policies as words (Jazzy on), else numbers

    @property
    def range_topic(self) -> Topic:
        return RANGE if self.range_variance else RANGE_WITHOUT_VARIANCE

    @property
    def topics(self) -> tuple[Topic, ...]:
        """What a run publishes with ``--ros2`` and an MCAP file holds."""
        return (self.range_topic, DISLIKE, MOMENTARY, PHASE, JOINT_TARGETS)


DISTROS = {
    **{name: Distro(name, False, qos_words=False) for name in ("foxy", "galactic", "humble")},
    "iron": Distro("iron", True, qos_words=False),
    **{name: Distro(name, True) for name in ("jazzy", "kilted", "lyrical", "rolling")},
}


def ros2_distro(given: str | None) -> Distro:
    """The release of ``--ros2-distro`` (in any case), else of ``ROS_DISTRO`` (a sourced
    ROS 2 sets it), else Jazzy; a name not known is the user's error."""
    if given is not None:
        where, name = "--ros2-distro", given
    else:
        where, name = "ROS_DISTRO", os.environ.get("ROS_DISTRO", "").strip() or "jazzy"
    distro = DISTROS.get(name.casefold())
    if distro is None:
        raise InputError(
            Problem(
                f"{name!r} is not a ROS 2 release avoidctl knows: one of {', '.join(DISTROS)} "
                "(a later release has Jazzy's layouts: --ros2-distro jazzy)",
                field=where,
            )
        )
    return distro


# The myCobot 280's joints as its URDF (elephantrobotics' mycobot_description) names them.
JOINT_NAMES = (
    "joint2_to_joint1",
    "joint3_to_joint2",
    "joint4_to_joint3",
    "joint5_to_joint4",
    "joint6_to_joint5",
    "joint6output_to_joint6",
)
SENSOR_FRAME_ID = "avoidctl_sensor"
HC_SR04_FIELD_OF_VIEW_RAD = math.radians(15.0)


@dataclass(frozen=True, slots=True)
class FrameValues:
    """What one frame publishes: its time, the filtered distance, s, n, the phase and the
    joint targets sent (degrees, as the log has them); whether the frame had a reading
    (``measured``), and each sensor's raw reading when there are several (None: none)."""

    stamp_ns: int
    distance_cm: float
    s: float
    n: float
    phase: str
    targets_deg: tuple[float, ...]
    measured: bool = True
    each: tuple[tuple[str, float | None], ...] = ()  # several sensors: (name, raw cm)


def sensor_topic(distro: Distro, name: str) -> Topic:
    """The Range of sensor ``name`` of several, as node avoidctl's own: ``~/range/NAME``
    (``ros2_names.sensor_topic``), live and in an export alike."""
    own = f"/{DEFAULT_NODE}/" + names.sensor_topic(name).removeprefix("~/")
    return Topic(own, distro.range_topic.type, distro.range_topic.definition)


def range_metres(distance_cm: float, clamp_cm: tuple[float, float]) -> float:
    """A distance as Range.msg wants it: ``+Inf`` beyond the clamp's far limit (nobody
    there, REP 117), ``min_range`` below its near limit (a hand touching: Range.msg says
    a value below min_range is discarded), else in metres."""
    low, high = clamp_cm
    if distance_cm > high:
        return math.inf
    return max(distance_cm, low) / 100


def _range(
    stamp: dict[str, int],
    distance_cm: float,
    clamp_cm: tuple[float, float],
    distro: Distro,
) -> dict[str, Any]:
    reading: dict[str, Any] = {
        "header": {"stamp": stamp, "frame_id": SENSOR_FRAME_ID},  # the one tf_static places
        "radiation_type": 0,  # ULTRASOUND
        "field_of_view": HC_SR04_FIELD_OF_VIEW_RAD,
        "min_range": clamp_cm[0] / 100,
        "max_range": clamp_cm[1] / 100,
        "range": range_metres(distance_cm, clamp_cm),
    }
    if distro.range_variance:
        reading["variance"] = 0.0  # not known
    return reading


def messages(
    values: FrameValues, clamp_cm: tuple[float, float], distro: Distro
) -> dict[Topic, dict[str, Any]]:
    """A frame's messages in ``distro``'s layouts, each as nested dicts of its fields. The
    Range's limits are the profile's clamp; a frame without a reading has no Range (nor
    has a sensor of several without one)."""
    sec, nanosec = divmod(values.stamp_ns, 1_000_000_000)
    stamp = {"sec": sec, "nanosec": nanosec}
    ranges = {distro.range_topic: _range(stamp, values.distance_cm, clamp_cm, distro)}
    each = {
        sensor_topic(distro, name): _range(stamp, cm, clamp_cm, distro)
        for name, cm in values.each
        if cm is not None
    }
    return {
        **(ranges if values.measured else {}),
        DISLIKE: {"data": values.s},
        MOMENTARY: {"data": values.n},
        PHASE: {"data": values.phase},
        JOINT_TARGETS: {
            "header": {"stamp": stamp, "frame_id": ""},
            "name": list(JOINT_NAMES),
            "position": [math.radians(x) for x in values.targets_deg],
            "velocity": [],
            "effort": [],
        },
        **each,
    }


@dataclass(frozen=True, slots=True)
class Event:
    """Something that happened in a run: an avoidance shown or masked, a mark, a note."""

    kind: str
    frame: int
    time_s: float
    details: dict[str, Any]

    def message(self) -> dict[str, Any]:
        """As the events topic (``EVENTS``) has it: a std_msgs/String holding JSON."""
        fields = {"kind": self.kind, "frame": self.frame, "time_s": self.time_s}
        return {"data": json.dumps(fields | {"details": self.details})}


def offered_qos_profiles(distro: Distro) -> str:
    """The QoS a run's publishers offer (reliable, volatile, keep last 10, no deadline,
    lifespan or lease), as rosbag2 of ``distro`` writes it in an MCAP channel's
    ``offered_qos_profiles``: YAML, a list of one profile, its policies as words from
    Jazzy on (rosbag2's metadata version 9), as rmw's enum numbers before."""
    words = ("keep_last", "reliable", "volatile", "automatic")
    history, reliability, durability, liveliness = words if distro.qos_words else (1, 1, 2, 1)
    forever = "\n    sec: 9223372036\n    nsec: 854775807"  # RMW_DURATION_INFINITE
    return (
        f"- history: {history}\n  depth: 10\n  reliability: {reliability}\n"
        f"  durability: {durability}\n  deadline:{forever}\n  lifespan:{forever}\n"
        f"  liveliness: {liveliness}\n  liveliness_lease_duration:{forever}\n"
        "  avoid_ros_namespace_conventions: false"
    )
