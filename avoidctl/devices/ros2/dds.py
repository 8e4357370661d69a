"""The DDS side of a ROS 2 peer: one participant per domain, ROS 2's topic names, and
the subscriber and publisher every ROS 2 source and sink of avoidctl is made of.

A source reads a topic once a frame: ``Subscription.take()`` hands over what arrived
since the last frame, newest last, and never waits. Any ROS 2 input (the Range source,
an audience count) is a ``Subscription`` of its message type plus what its values mean.

The participant says what rmw_cyclonedds's do (USER_DATA ``enclave=/;``), and every
``Subscription`` and ``Publisher`` is noted in ``endpoints``: the node's readers and
writers, which ``avoidctl.devices.ros2.node`` names in ``ros_discovery_info``.
"""

from __future__ import annotations

import functools
import os
import re
import uuid
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Generic, TypeVar

from avoidctl.errors import InputError, Problem, require_extra

if TYPE_CHECKING:
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.idl import IdlStruct

# CYCLONEDDS_URI for DDS on this machine alone: the loopback, no multicast, peers found
# by unicast on 127.0.0.1 (the tests and bench/ros2_latency.py use it; so can a user).
LOOPBACK_URI = (
    "<CycloneDDS><Domain Id='any'><General><Interfaces><NetworkInterface name='lo'/>"
    "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
    "<ParticipantIndex>auto</ParticipantIndex><Peers><Peer address='127.0.0.1'/></Peers>"
    "</Discovery></Domain></CycloneDDS>"
)
ENCLAVE = b"enclave=/;"  # the participant USER_DATA of a ROS 2 node (rmw_cyclonedds)
MAX_DOMAIN_ID = 232  # the highest domain id DDS's standard port mapping gives ports to
_NAME = re.compile(r"^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")
M = TypeVar("M", bound="IdlStruct")


def domain_id(given: int | None) -> int:
    """The domain a run joins: ``--ros2-domain``, else ``ROS_DOMAIN_ID``, else 0."""
    if given is not None:
        where, value = "--ros2-domain", str(given)
    else:
        where, value = "ROS_DOMAIN_ID", os.environ.get("ROS_DOMAIN_ID", "").strip() or "0"
    if not value.isdigit() or int(value) > MAX_DOMAIN_ID:
        raise InputError(
            Problem(
                f"a ROS 2 domain id is a whole number 0..{MAX_DOMAIN_ID}, not {value!r}",
                field=where,
            )
        )
    return int(value)


def topic_name(name: str, where: str) -> str:
    """A ROS 2 topic name made absolute (``hand_range`` is ``/hand_range``), checked."""
    if not _NAME.match(name):
        raise InputError(
            Problem(
                f"{name!r} is not a ROS 2 topic name (letters, digits and _ in parts "
                "between /, none starting with a digit), e.g. /hand_range",
                field=where,
            )
        )
    return name if name.startswith("/") else "/" + name


def dds_topic(name: str) -> str:
    """ROS 2's DDS topic for a topic name: ``/hand_range`` is ``rt/hand_range``."""
    return "rt" + name


def require_cyclonedds() -> None:
    """The user's error, saying what to install, when the ``ros2`` extra is not there."""
    require_extra("ros2", "ROS 2")


@functools.cache
def participant(domain: int) -> DomainParticipant:
    """The process's one participant on ``domain``, shared by its sources and sinks (one
    discovery, one set of sockets)."""
    require_cyclonedds()
    from cyclonedds.core import DDSException, Policy, Qos
    from cyclonedds.domain import DomainParticipant

    try:
        return DomainParticipant(domain, qos=Qos(Policy.Userdata(ENCLAVE)))
    except DDSException as exc:  # a CYCLONEDDS_URI that does not parse, say
        raise InputError(
            Problem(f"cannot join ROS 2 domain {domain}: {exc}", field="CYCLONEDDS_URI")
        ) from None


@dataclass
class Endpoints:
    """The GUIDs of the process's readers and writers on one domain, in creation order."""

    readers: list[uuid.UUID] = field(default_factory=list)
    writers: list[uuid.UUID] = field(default_factory=list)


@functools.cache
def endpoints(domain: int) -> Endpoints:
    """The readers and writers of ``Subscription`` and ``Publisher`` on ``domain``."""
    return Endpoints()


class Subscription(Generic[M]):
    """A topic read once a frame, as ROS 2 sensor drivers are read: best effort (it
    matches reliable and best-effort publishers alike), the last few messages kept;
    ``reliable`` for a command, which must not be lost (it matches reliable publishers,
    ROS 2's default, only).

    ``latched``: also what a transient-local publisher (ROS 2's latched topic) published
    before the run began. A transient-local reader matches only transient-local
    publishers (DDS's durability rule), so a second reader takes those; a message both
    readers got is taken once."""

    DEPTH = 10

    def __init__(
        self,
        domain: int,
        name: str,
        kind: type[M],
        *,
        reliable: bool = False,
        latched: bool = False,
    ) -> None:
        from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
        from cyclonedds.core import Policy, Qos
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        self.name = name
        self.kind = kind
        delivery = Policy.Reliability.Reliable(0) if reliable else Policy.Reliability.BestEffort
        qos = Qos(delivery, Policy.History.KeepLast(self.DEPTH))
        dds = participant(domain)
        topic = Topic(dds, dds_topic(name), kind)
        self._reader: DataReader[M] = DataReader(dds, topic, qos=qos)
        durable = Qos(
            Policy.Reliability.Reliable(0),
            Policy.Durability.TransientLocal,
            Policy.History.KeepLast(self.DEPTH),
        )
        self._latched = [DataReader(dds, topic, qos=durable)] if latched else []
        endpoints(domain).readers.extend(r.guid for r in (self._reader, *self._latched))
        # every publication the domain knows of, to name what is there when nothing comes
        self._publications = BuiltinDataReader(dds, BuiltinTopicDcpsPublication)

    def take(self) -> list[M]:
        """The messages that arrived since the last call, oldest first; [] when none did
        (a publisher leaving is a sample without data, not a message)."""
        taken = [
            s
            for reader in (self._reader, *self._latched)
            for s in reader.take(N=self.DEPTH)
            if isinstance(s, self.kind)
        ]
        if not self._latched:
            return taken
        once = {_origin(s): s for s in taken}
        return [once[key] for key in sorted(once, key=lambda key: key[1])]

    def publishers(self) -> tuple[int, list[str]]:
        """How many publishers this reader is matched with, and the type names of the
        others on the same topic (another message, or another layout of this one)."""
        matched = self._reader.get_subscription_matched_status().current_count  # type: ignore[no-untyped-call]
        ours = {str(key) for key in self._reader.get_matched_publications()}
        others = [
            str(p.type_name)
            for p in self._publications.read(N=256)
            if p.topic_name == dds_topic(self.name) and str(p.key) not in ours
        ]
        return matched, others


def _origin(sample: Any) -> tuple[int, int]:
    """Who wrote a sample, and when (its writer's clock, ns): the same in both readers."""
    info = sample.sample_info
    return info.publication_handle, info.source_timestamp


class Publisher(Generic[M]):
    """A topic written once a frame with ROS 2's default QoS (reliable, keep last 10):
    ``ros2 topic echo`` and ``ros2 bag record`` take it as published, and a slow reader
    never holds up the loop (keep-last drops the oldest). ``latched``: as tf2's static
    broadcaster, transient local and keep last 1, so a reader that comes later gets the
    last message too."""

    def __init__(self, domain: int, name: str, kind: type[M], *, latched: bool = False) -> None:
        from cyclonedds.core import Policy, Qos
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic

        self.name = name
        qos = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(10))
        if latched:
            qos = Qos(
                Policy.Reliability.Reliable(0),
                Policy.History.KeepLast(1),
                Policy.Durability.TransientLocal,
            )
        dds = participant(domain)
        self._writer: DataWriter[M] = DataWriter(dds, Topic(dds, dds_topic(name), kind), qos=qos)
        endpoints(domain).writers.append(self._writer.guid)

    def write(self, message: M) -> None:
        self._writer.write(message)
