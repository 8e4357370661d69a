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
from cyclonedds.idl.types import float32, float64, int32, sequence, uint8, uint32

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
