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

import itertools
import json
import math
import signal
import time
from collections.abc import Callable, Iterator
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
from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.records.ros2_topics import JOINT_NAMES
from harness import NEUTRAL, assert_arm_safe, finish, hand_at, rows, start_run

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


@pytest.fixture
def cobot() -> Iterator[VirtualMyCobot]:
    with VirtualMyCobot(angles=NEUTRAL) as device:
        yield device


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
    with VirtualMyCobot(angles=NEUTRAL) as arm:
        proc = start_run(
            "ros2:hand_range",
            arm.path,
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
            # the audience's two readers: volatile, and transient local for a latched count
            ("rt/lab/people", "std_msgs::msg::dds_::UInt8_"),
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


# --- what a robot node publishes ---------------------------------------------------------


def test_a_robot_nodes_topics(tmp_path: Path, domain: int, cobot: VirtualMyCobot) -> None:
    """joint_states: the arm's measured angles (at neutral until it moves, then not), in
    radians, named as the URDF names them; tf_static (latched, read by a peer that joins
    late): avoidctl_sensor in g_base at the profile's sensor_mount; diagnostics once a
    second with the loop, the sensor and the arm; ~/events: one JSON object per event,
    the avoidances as the log marks them."""
    log = tmp_path / "run.csv"
    peer = Peer(domain)
    peer.read("rt/joint_states", msg.JointState)
    peer.read("rt/diagnostics", msg.DiagnosticArray)
    peer.read("rt/avoidctl/events", msg.String)
    with VirtualArduino(hand_at(3.0), noise=False) as sensor:
        proc = start_run(
            sensor.path,
            cobot.path,
            log,
            "--ros2",
            "--ros2-domain",
            str(domain),
            "--duration",
            "5",
            "--set",
            "robot.sensor_mount.xyz_m=[0.3, -0.1, 0.02]",
            "--set",
            "robot.sensor_mount.rpy_deg=[0, 0, 90]",
        )
        while len(rows(log)) < 10 and proc.poll() is None:
            peer.take()
            time.sleep(0.05)
        late = Peer(domain)
        late.read("rt/tf_static", msg.TFMessage, latched=True)
        while proc.poll() is None:
            peer.take()
            late.take()
            time.sleep(0.05)
        code, _out, err = finish(proc)
    peer.take()
    late.take()
    assert code == 0, err
    assert_arm_safe(cobot)
    frames = rows(log)
    # the measured angles: one set a frame or so, stamped in order
    joints = peer.got["rt/joint_states"]
    assert len(joints) >= len(frames) // 2
    assert all(j.name == list(JOINT_NAMES) for j in joints)
    stamps = [j.header.stamp.sec + j.header.stamp.nanosec * 1e-9 for j in joints]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    neutral = [math.radians(a) for a in NEUTRAL]
    assert joints[0].position == pytest.approx(neutral, abs=1e-3)  # idle at first
    moved = [j for j in joints if j.position != pytest.approx(neutral, abs=1e-3)]
    assert moved, "the arm moved and the angles said so"
    targets = {tuple(float(r[f"target_j{k}"]) for k in range(1, 7)) for r in frames}
    measured = [tuple(round(math.degrees(x), 2) for x in j.position) for j in moved]
    assert any(m not in targets for m in measured)  # measured on the way, not the targets
    # the sensor's place, once, latched
    (tf,) = late.got["rt/tf_static"]
    (transform,) = tf.transforms
    assert (transform.header.frame_id, transform.child_frame_id) == ("g_base", "avoidctl_sensor")
    t, q = transform.transform.translation, transform.transform.rotation
    assert (t.x, t.y, t.z) == (0.3, -0.1, 0.02)
    half = math.sqrt(0.5)  # 90 degrees about z
    assert (q.x, q.y, q.z, q.w) == pytest.approx((0.0, 0.0, half, half), abs=1e-12)
    # diagnostics: a second apart, each with the three parts
    health = peer.got["rt/diagnostics"]
    assert len(health) >= 3
    times = [d.header.stamp.sec + d.header.stamp.nanosec * 1e-9 for d in health]
    assert all(b - a >= 0.999 for a, b in itertools.pairwise(times))
    for array in health:
        parts = {s.name: s for s in array.status}
        assert set(parts) == {"avoidctl: loop", "avoidctl: sensor", "avoidctl: arm"}
        assert (parts["avoidctl: sensor"].hardware_id, parts["avoidctl: arm"].hardware_id) == (
            sensor.path,
            cobot.path,
        )
        assert parts["avoidctl: arm"].level == 0 and parts["avoidctl: sensor"].level == 0
        loop = {kv.key: kv.value for kv in parts["avoidctl: loop"].values}
        assert {"rate_hz", "worst_frame_ms", "overruns", "skipped_deadlines"} <= set(loop)
    assert float(loop["rate_hz"]) > 0
    # the events: every avoidance the log marks, felt and shown (nobody watching)
    events = [json.loads(m.data) for m in peer.got["rt/avoidctl/events"]]
    avoided = [int(r["frame"]) for r in frames if r["event"] == "avoid"]
    assert avoided, "the hand at 3 cm is avoided"
    for kind in ("felt", "avoidance"):
        assert [e["frame"] for e in events if e["kind"] == kind] == avoided
    first = next(e for e in events if e["kind"] == "avoidance")
    row = frames[avoided[0] - int(frames[0]["frame"])]
    assert (first["details"]["motion"], first["details"]["s"]) == (row["motion"], float(row["s"]))


def test_several_sensors_each_have_a_range_topic(tmp_path: Path, domain: int) -> None:
    """A profile with sensors left and front-1: ~/range/left and ~/range/front_1 carry each
    one's reading as the log has it (none published where it had none)."""
    from avoidctl.devices.virtual.scenes import WALL_CM
    from conftest import DEFAULT_PROFILE

    profile = tmp_path / "two.yaml"
    two = "sensors:\n  each:\n    - name: left\n    - name: front-1\n"
    profile.write_text(DEFAULT_PROFILE.read_text() + two)
    log = tmp_path / "run.csv"
    peer = Peer(domain)
    names = {"left": "rt/avoidctl/range/left", "front-1": "rt/avoidctl/range/front_1"}
    for name in names.values():
        peer.read(name, msg.Range)
    scene = [(WALL_CM, 30.0)] * 600  # the hand in front of the second only
    with VirtualArduino(scene, sensors=2) as sensor:
        proc = start_run(
            sensor.path,
            "none",
            log,
            "-p",
            str(profile),
            "--ros2",
            "--ros2-domain",
            str(domain),
            "--duration",
            "3",
        )
        while proc.poll() is None:
            peer.take()
            time.sleep(0.05)
        code, _out, err = finish(proc)
    peer.take()
    assert code == 0, err
    frames = rows(log)
    for k, name in enumerate(names.values(), start=1):
        logged = [float(r[f"distance_raw_cm_{k}"]) for r in frames if r[f"distance_raw_cm_{k}"]]
        got = [m.range * 100 for m in peer.got[name]]
        assert len(logged) - 3 <= len(got) <= len(logged), name
        assert got == pytest.approx(logged[len(logged) - len(got) :], rel=1e-6), name
        assert all(m.header.frame_id == "avoidctl_sensor" for m in peer.got[name])
    assert {round(x) for x in [m.range * 100 for m in peer.got[names["front-1"]]]} == {30}


# --- the stop input ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "topic"),
    [
        ([], "rt/avoidctl/stop"),
        (["--ros2-namespace", "lab", "--ros2-stop", "/cell/estop"], "rt/cell/estop"),
    ],
    ids=["own", "remapped"],
)
def test_a_stop_message_ends_the_run_as_asked(
    tmp_path: Path, domain: int, cobot: VirtualMyCobot, args: list[str], topic: str
) -> None:
    """std_msgs/Empty on the stop input: the run ends at the next frame, the arm back at
    neutral and held, exit 0, end reason ros2-stop in the sidecar."""
    log = tmp_path / "run.csv"
    peer = Peer(domain)
    stop = peer.writer(topic, msg.Empty)
    with VirtualArduino(hand_at(20.0), noise=False) as sensor:
        proc = start_run(
            sensor.path, cobot.path, log, "--ros2", "--ros2-domain", str(domain), *args
        )
        until(lambda: len(rows(log)) >= 30 or proc.poll() is not None, "the run never ran")
        until(
            lambda: stop.get_publication_matched_status().current_count > 0,  # type: ignore[no-untyped-call]
            "the run's stop input never matched",
        )
        stop.write(msg.Empty())
        code, _out, err = finish(proc, timeout_s=60)
    assert code == 0, err
    assert_arm_safe(cobot)
    sidecar = json.loads(log.with_suffix(".run.json").read_text())
    assert (sidecar["end_reason"], sidecar["exit_status"]) == ("ros2-stop", 0)
    assert "run ended (ros2-stop)" in _out


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--ros2-name", "9lives"], "--ros2-name"),
        (["--ros2-name", "a/b"], "--ros2-name"),
        (["--ros2-namespace", "lab//x"], "--ros2-namespace"),
        (["--ros2-stop", "stop now"], "--ros2-stop"),
    ],
)
def test_node_name_mistakes_are_named(tmp_path: Path, args: list[str], named: str) -> None:
    from conftest import run_cli

    log = tmp_path / "run.csv"
    done = run_cli(
        "run",
        "--sensor",
        "loop://",
        "--arm",
        "none",
        "--no-live",
        "--ros2",
        "--log",
        str(log),
        "--duration",
        "1",
        *args,
    )
    assert done.returncode == 2, done.stderr
    assert named in done.stderr and "Traceback" not in done.stderr
    assert not log.exists()


# --- the DDS types against the ROS 2 .msg files ------------------------------------------

RULE = "=" * 80 + "\n"
TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
HEADER = f"MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n{RULE}{TIME}"
MSG_FILES = {  # as the packages' .msg files have them, comments left out
    "rmw_dds_common/msg/ParticipantEntitiesInfo": (
        "Gid gid\nNodeEntitiesInfo[] node_entities_info_seq\n"
        f"{RULE}MSG: rmw_dds_common/NodeEntitiesInfo\nstring<=256 node_namespace\n"
        "string<=256 node_name\nGid[] reader_gid_seq\nGid[] writer_gid_seq\n"
        f"{RULE}MSG: rmw_dds_common/Gid\nchar[GID] data\n"
    ),
    "tf2_msgs/msg/TFMessage": (
        "geometry_msgs/TransformStamped[] transforms\n"
        f"{RULE}MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\n"
        "string child_frame_id\nTransform transform\n"
        f"{RULE}MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n"
        f"{RULE}MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
        f"{RULE}MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\n"
        f"float64 w 1\n{RULE}{HEADER}"
    ),
    "diagnostic_msgs/msg/DiagnosticArray": (
        "std_msgs/Header header\nDiagnosticStatus[] status\n"
        f"{RULE}MSG: diagnostic_msgs/DiagnosticStatus\nbyte OK=0\nbyte WARN=1\nbyte ERROR=2\n"
        "byte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\n"
        f"KeyValue[] values\n{RULE}MSG: diagnostic_msgs/KeyValue\nstring key\nstring value\n"
        f"{RULE}{HEADER}"
    ),
    "std_msgs/msg/Empty": "",
}


@pytest.mark.parametrize("gid", [16, 24], ids=["iron-on", "to-humble"])
def test_the_node_types_encode_as_the_msg_files(gid: int) -> None:
    """avoidctl's DDS types of the node's messages give, byte for byte, the CDR that
    mcap_ros2 makes from the .msg files (rmw_dds_common's Gid: 24 bytes to Humble)."""
    from mcap_ros2._dynamic import serialize_dynamic

    from avoidctl.config.profile import SensorMount
    from avoidctl.devices.ros2.sink import sensor_transform

    humble = gid == 24
    guid = [(7 * k + 3) % 128 for k in range(gid)]  # mcap_ros2 packs a char as signed
    info = {
        "gid": {"data": guid},
        "node_entities_info_seq": [
            {
                "node_namespace": "/lab",
                "node_name": "robot",
                "reader_gid_seq": [{"data": guid[::-1]}],
                "writer_gid_seq": [{"data": guid}, {"data": [0] * gid}],
            }
        ],
    }
    gid_of = msg.GidHumble if humble else msg.Gid
    node = msg.NodeEntitiesInfoHumble if humble else msg.NodeEntitiesInfo
    writers = [gid_of(guid), gid_of([0] * gid)]
    entities = node("/lab", "robot", [gid_of(guid[::-1])], writers)
    kind = msg.ParticipantEntitiesInfoHumble if humble else msg.ParticipantEntitiesInfo
    ours = kind(gid=gid_of(guid), node_entities_info_seq=[entities])
    mount = SensorMount(xyz_m=(0.3, -0.1, 0.02), rpy_deg=(10, -20, 90))
    stamp = msg.Time(1_797_280_945, 123_456_789)
    tf = msg.TFMessage([sensor_transform(mount, stamp)])
    health = msg.DiagnosticArray(
        msg.Header(stamp),
        [msg.DiagnosticStatus(2, "robot: arm", "lost", "/dev/ttyAMA0", [msg.KeyValue("k", "v")])],
    )
    t = tf.transforms[0]
    cases = {
        "rmw_dds_common/msg/ParticipantEntitiesInfo": (info, ours),
        "tf2_msgs/msg/TFMessage": (
            {
                "transforms": [
                    {
                        "header": {
                            "stamp": {"sec": stamp.sec, "nanosec": stamp.nanosec},
                            "frame_id": "g_base",
                        },
                        "child_frame_id": "avoidctl_sensor",
                        "transform": {
                            "translation": vars(t.transform.translation),
                            "rotation": vars(t.transform.rotation),
                        },
                    }
                ]
            },
            tf,
        ),
        "diagnostic_msgs/msg/DiagnosticArray": (
            {
                "header": {"stamp": {"sec": stamp.sec, "nanosec": stamp.nanosec}, "frame_id": ""},
                "status": [
                    {
                        "level": 2,
                        "name": "robot: arm",
                        "message": "lost",
                        "hardware_id": "/dev/ttyAMA0",
                        "values": [{"key": "k", "value": "v"}],
                    }
                ],
            },
            health,
        ),
        "std_msgs/msg/Empty": ({}, msg.Empty()),
    }
    for name, (values, message) in cases.items():
        definition = MSG_FILES[name].replace("[GID]", f"[{gid}]")
        encoded = serialize_dynamic(name, definition)[name](values)
        assert bytes(encoded) == message.serialize(), name
