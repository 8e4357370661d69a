"""The ROS 2 messages avoidctl reads and writes, as DDS types: ROS 2's names
(``sensor_msgs::msg::dds_::Range_``) and layouts, so a ROS 2 node on the same domain reads
and writes them as its own. Field for field these are the ros2msg definitions of
``avoidctl.records.ros2_topics`` (the tests check that both encode to the same bytes).

Range comes in two layouts, one DDS type name: Iron's and later, with ``variance`` last,
and Humble's without it; ``ros_types`` gives a release's.
"""

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import (
    array,
    bounded_str,
    byte,
    float32,
    float64,
    int32,
    sequence,
    uint8,
    uint32,
)

from avoidctl.records.ros2_topics import Distro

if TYPE_CHECKING:  # what the sequences hold, for mypy (cyclonedds types them loosely)
    Strings = list[str]
    Doubles = list[float]
else:
    Strings = sequence[str]
    Doubles = sequence[float64]


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Range(IdlStruct, typename="sensor_msgs::msg::dds_::Range_"):
    header: Header = field(default_factory=Header)
    radiation_type: uint8 = 0
    field_of_view: float32 = 0.0
    min_range: float32 = 0.0
    max_range: float32 = 0.0
    range: float32 = 0.0
    variance: float32 = 0.0


@dataclass
class RangeWithoutVariance(IdlStruct, typename="sensor_msgs::msg::dds_::Range_"):
    """Range as ROS 2 Humble (and earlier) has it."""

    header: Header = field(default_factory=Header)
    radiation_type: uint8 = 0
    field_of_view: float32 = 0.0
    min_range: float32 = 0.0
    max_range: float32 = 0.0
    range: float32 = 0.0


AnyRange = Range | RangeWithoutVariance


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: float64 = 0.0


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


@dataclass
class UInt8(IdlStruct, typename="std_msgs::msg::dds_::UInt8_"):
    data: uint8 = 0


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: Strings = field(default_factory=list)
    position: Doubles = field(default_factory=list)
    velocity: Doubles = field(default_factory=list)
    effort: Doubles = field(default_factory=list)


# ROS4HRI (ros4hri/hri_msgs, its ROS 2 branch): what a person tracker publishes


@dataclass
class IdsList(IdlStruct, typename="hri_msgs::msg::dds_::IdsList_"):
    """The people (faces, bodies, voices) tracked now, by id: /humans/persons/tracked."""

    header: Header = field(default_factory=Header)
    ids: Strings = field(default_factory=list)


def range_type(distro: Distro) -> type[AnyRange]:
    """sensor_msgs/Range in ``distro``'s layout."""
    return Range if distro.range_variance else RangeWithoutVariance


def ros_types(distro: Distro) -> dict[str, type[IdlStruct]]:
    """The DDS type of each ROS 2 type avoidctl reads or writes, in ``distro``'s layouts."""
    return {
        "sensor_msgs/msg/Range": range_type(distro),
        "std_msgs/msg/Float64": Float64,
        "std_msgs/msg/String": String,
        "std_msgs/msg/UInt8": UInt8,
        "sensor_msgs/msg/JointState": JointState,
    }


M = TypeVar("M", bound=IdlStruct)


def from_dict(kind: type[M], values: dict[str, Any]) -> M:
    """A message from the plain form the frame mapping and the MCAP writer use (nested
    dicts), nested messages built the same way."""
    hints = typing.get_type_hints(kind)
    built = {}
    for name, value in values.items():
        hint = hints[name]
        nested = isinstance(hint, type) and dataclasses.is_dataclass(hint)
        built[name] = from_dict(hint, value) if nested else value
    return kind(**built)


# --- what a ROS 2 node publishes besides its frames (avoidctl.devices.ros2.node) --------
# Written from the .msg files of rmw_dds_common, geometry_msgs, tf2_msgs, diagnostic_msgs
# and std_msgs; a ROS ``char`` is an IDL uint8, ``byte`` an octet, and an empty message
# has rosidl's one placeholder member.

if TYPE_CHECKING:  # as mypy sees them
    Seq = list
    Bytes16 = list[int]
    Bytes24 = list[int]
    Name = str
else:
    Seq = sequence
    Bytes16 = array[uint8, 16]
    Bytes24 = array[uint8, 24]
    Name = bounded_str[256]


@dataclass
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    """An entity's DDS GUID, as rmw_dds_common 2.0 and later have it (Iron on)."""

    data: Bytes16 = field(default_factory=lambda: [0] * 16)


@dataclass
class GidHumble(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    """The GUID padded with zeros to 24 bytes, as rmw_dds_common 1.x has it (to Humble)."""

    data: Bytes24 = field(default_factory=lambda: [0] * 24)


@dataclass
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: Name = ""
    node_name: Name = ""
    reader_gid_seq: Seq[Gid] = field(default_factory=list)
    writer_gid_seq: Seq[Gid] = field(default_factory=list)


@dataclass
class NodeEntitiesInfoHumble(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: Name = ""
    node_name: Name = ""
    reader_gid_seq: Seq[GidHumble] = field(default_factory=list)
    writer_gid_seq: Seq[GidHumble] = field(default_factory=list)


@dataclass
class ParticipantEntitiesInfo(
    IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"
):
    gid: Gid = field(default_factory=Gid)
    node_entities_info_seq: Seq[NodeEntitiesInfo] = field(default_factory=list)


@dataclass
class ParticipantEntitiesInfoHumble(
    IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"
):
    gid: GidHumble = field(default_factory=GidHumble)
    node_entities_info_seq: Seq[NodeEntitiesInfoHumble] = field(default_factory=list)


AnyParticipantInfo = ParticipantEntitiesInfo | ParticipantEntitiesInfoHumble


@dataclass
class Empty(IdlStruct, typename="std_msgs::msg::dds_::Empty_"):
    structure_needs_at_least_one_member: uint8 = 0


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: Seq[TransformStamped] = field(default_factory=list)


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: byte = 0  # OK 0, WARN 1, ERROR 2, STALE 3
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: Seq[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header = field(default_factory=Header)
    status: Seq[DiagnosticStatus] = field(default_factory=list)
