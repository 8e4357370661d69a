"""The run as a ROS 2 node, checked from outside by a cyclonedds peer of the test's own (a
participant apart from the run's, as a ROS 2 tool's is) against real `avoidctl run`
processes: what rmw_cyclonedds publishes for a node (ros_discovery_info, the participant's
USER_DATA) so that `ros2 node list` and `ros2 topic info -v` show it; the topics a robot
node publishes (joint_states, tf_static, diagnostics, events, a Range per sensor); the
stop input; names under --ros2-name and --ros2-namespace, inputs remapped. The DDS types
are checked against the ROS 2 .msg files themselves (their text below, as the packages
have it), through mcap_ros2's own CDR serializer.

DDS runs on the loopback only (the ``domain`` fixture), each test on its own domain.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("cyclonedds")

from cyclonedds.builtin import (
    BuiltinDataReader,
    BuiltinTopicDcpsParticipant,
    BuiltinTopicDcpsPublication,
    BuiltinTopicDcpsSubscription,
)
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from avoidctl.devices.ros2 import messages as msg
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from harness import NEUTRAL, finish, rows, start_run

RELIABLE = Policy.Reliability.Reliable(duration(seconds=1))


class Peer:
    """A participant of the test's own on ``domain``: what DDS discovers, and readers as
    a ROS 2 node's (reliable, every message kept)."""

    def __init__(self, domain: int) -> None:
        self.dds = DomainParticipant(domain)
        self.participants = BuiltinDataReader(self.dds, BuiltinTopicDcpsParticipant)
        self.publications = BuiltinDataReader(self.dds, BuiltinTopicDcpsPublication)
        self.subscriptions = BuiltinDataReader(self.dds, BuiltinTopicDcpsSubscription)
        self.got: dict[str, list[Any]] = {}
        self._readers: dict[str, tuple[DataReader[Any], type[Any]]] = {}

    def read(self, dds_name: str, kind: type[Any], latched: bool = False) -> None:
        """``latched``: transient local, as a reader of tf_static or ros_discovery_info."""
        durable = [Policy.Durability.TransientLocal] if latched else []
        qos = Qos(RELIABLE, Policy.History.KeepLast(1000), *durable)
        topic = Topic(self.dds, dds_name, kind)
        self._readers[dds_name] = (DataReader(self.dds, topic, qos=qos), kind)
        self.got[dds_name] = []

    def take(self) -> None:
        for name, (reader, kind) in self._readers.items():
            self.got[name] += [s for s in reader.take(N=1000) if isinstance(s, kind)]

    def writer(self, dds_name: str, kind: type[Any]) -> DataWriter[Any]:
        qos = Qos(RELIABLE, Policy.History.KeepLast(10))
        return DataWriter(self.dds, Topic(self.dds, dds_name, kind), qos=qos)


def until(condition: Callable[[], bool], what: str, timeout_s: float = 30) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


# --- ros_discovery_info: the node as ROS 2 tools find it ---------------------------------


@pytest.mark.parametrize(
    ("distro", "info_kind", "gid_bytes"),
    [("jazzy", msg.ParticipantEntitiesInfo, 16), ("humble", msg.ParticipantEntitiesInfoHumble, 24)],
)
def test_ros2_tools_see_the_node_its_topics_and_their_gids(
    tmp_path: Path, domain: int, distro: str, info_kind: type[Any], gid_bytes: int
) -> None:
    """--ros2-name robot --ros2-namespace lab, the sensor and the audience read from
    relative names (remapped into the namespace): a peer that joins once the run is
    going reads ros_discovery_info (transient local) and finds node robot in /lab, its
    participant's GID and enclave, and as its writers and readers exactly the endpoints
    DDS discovered for that participant, on the topics under /lab; Humble's GIDs are 24
    bytes, the GUID then zeros."""
    log = tmp_path / "run.csv"
    peer = Peer(domain)
    kind = msg.RangeWithoutVariance if distro == "humble" else msg.Range
    hand = peer.writer("rt/lab/hand_range", kind)
    with VirtualMyCobot(angles=NEUTRAL) as cobot:
        proc = start_run(
            "ros2:hand_range",
            cobot.path,
            log,
            "--audience",
            "ros2:people",
            "--ros2",
            "--ros2-distro",
            distro,
            "--ros2-name",
            "robot",
            "--ros2-namespace",
            "lab",
            "--ros2-domain",
            str(domain),
            "--duration",
            "120",
        )
        while len(rows(log)) < 5 and proc.poll() is None:
            hand.write(kind(min_range=0.02, max_range=4.0, range=1.5))
            time.sleep(0.05)
        late = Peer(domain)  # joins now: the announcement is latched
        late.read("ros_discovery_info", info_kind, latched=True)

        def announced() -> list[Any]:
            late.take()
            return [
                (info, node)
                for info in late.got["ros_discovery_info"]
                for node in info.node_entities_info_seq
                if node.node_name == "robot"
            ]

        until(lambda: bool(announced()) or proc.poll() is not None, "no node robot announced")
        info, node = announced()[-1]
        participant = bytes(info.gid.data)
        ours = next(p for p in late.participants.read(N=100) if p.key.bytes == participant[:16])
        proc.send_signal(signal.SIGTERM)
        code, _out, err = finish(proc)
    assert code == 143, err
    assert "ROS 2 node /lab/robot" in err
    assert node.node_namespace == "/lab"
    assert len(participant) == gid_bytes and participant[16:] == bytes(gid_bytes - 16)
    assert b"enclave=/;" in bytes(ours.qos[Policy.Userdata].data)

    def endpoints(found: BuiltinDataReader[Any]) -> dict[bytes, tuple[str, str]]:
        return {
            e.key.bytes.ljust(gid_bytes, b"\0"): (e.topic_name, e.type_name)
            for e in found.read(N=1000)
            if e.participant_key == ours.key and e.topic_name != "ros_discovery_info"
        }

    writers, readers = endpoints(late.publications), endpoints(late.subscriptions)
    assert {bytes(g.data) for g in node.writer_gid_seq} == set(writers)
    assert {bytes(g.data) for g in node.reader_gid_seq} == set(readers)
    range_type = "sensor_msgs::msg::dds_::Range_"
    assert sorted(writers.values()) == sorted(
        [
            ("rt/lab/robot/range", range_type),
            ("rt/lab/robot/dislike", "std_msgs::msg::dds_::Float64_"),
            ("rt/lab/robot/momentary", "std_msgs::msg::dds_::Float64_"),
            ("rt/lab/robot/phase", "std_msgs::msg::dds_::String_"),
            ("rt/lab/robot/joint_targets", "sensor_msgs::msg::dds_::JointState_"),
            ("rt/lab/robot/events", "std_msgs::msg::dds_::String_"),
            ("rt/lab/joint_states", "sensor_msgs::msg::dds_::JointState_"),
            ("rt/lab/tf_static", "tf2_msgs::msg::dds_::TFMessage_"),
            ("rt/lab/diagnostics", "diagnostic_msgs::msg::dds_::DiagnosticArray_"),
        ]
    )
    assert sorted(readers.values()) == sorted(
        [
            ("rt/lab/hand_range", range_type),
            ("rt/lab/people", "std_msgs::msg::dds_::UInt8_"),
            ("rt/lab/robot/stop", "std_msgs::msg::dds_::Empty_"),
        ]
    )
    # the announcement's own QoS, as rmw_cyclonedds's: reliable, transient local, keep last 1
    discovery = next(
        p
        for p in late.publications.read(N=1000)
        if p.participant_key == ours.key and p.topic_name == "ros_discovery_info"
    )
    assert discovery.type_name == "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"
    assert discovery.qos[Policy.Durability] == Policy.Durability.TransientLocal
    assert discovery.qos[Policy.History] == Policy.History.KeepLast(1)
    assert isinstance(discovery.qos[Policy.Reliability], Policy.Reliability.Reliable)
