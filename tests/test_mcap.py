"""`avoidctl export LOG --format mcap`: the frame log as ROS 2 messages in an MCAP file,
read back with the MCAP reader and decoded with mcap-ros2-support's decoder (against the
schemas the file holds), message by message against the log, in Jazzy's layouts and in
Humble's; read again with rosbags (a rosbag2 reader of its own), as rosbag2 writes the
file: one schema a type, the QoS offered, the events; and `--format csv`, the log as
read."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mcap_ros2")

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from avoidctl.records.ros2_topics import DISTROS, FrameValues, messages, range_metres
from conftest import EXAMPLES, run_cli
from harness import rows

JOINTS = [
    "joint2_to_joint1",
    "joint3_to_joint2",
    "joint4_to_joint3",
    "joint5_to_joint4",
    "joint6_to_joint5",
    "joint6output_to_joint6",
]
TYPES = {
    "/avoidctl/range": "sensor_msgs/msg/Range",
    "/avoidctl/dislike": "std_msgs/msg/Float64",
    "/avoidctl/momentary": "std_msgs/msg/Float64",
    "/avoidctl/phase": "std_msgs/msg/String",
    "/avoidctl/joint_targets": "sensor_msgs/msg/JointState",
    "/avoidctl/events": "std_msgs/msg/String",
}
CLAMP_CM = (2.0, 450.0)  # the default profile's


@pytest.fixture(scope="module")
def frame_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A replay's frame log of the glitchy approach: idle, endurance and avoidance, held
    and missing readings."""
    log = tmp_path_factory.mktemp("mcap") / "frames.csv"
    source = EXAMPLES / "approach_retreat_glitches.csv"
    done = run_cli("replay", str(source), "-r", "acquaintance", "--out", str(log))
    assert done.returncode == 0, done.stderr
    return log


def _decoded(path: Path) -> dict[str, list[tuple[Any, Any, Any, Any]]]:
    by_topic: dict[str, list[tuple[Any, Any, Any, Any]]] = defaultdict(list)
    with path.open("rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            by_topic[channel.topic].append((schema, channel, message, decoded))
    return by_topic


def _check(
    frames: list[dict[str, str]],
    by_topic: dict[str, Any],
    start_ns: int,
    clamp_cm: tuple[float, float] = CLAMP_CM,
) -> None:
    """Every frame once on every topic, with the log's values, at the frame's time; a
    Range only for a frame with a reading (REP 117's +Inf for nobody there)."""
    assert set(by_topic) == set(TYPES)
    measured = [r for r in frames if r["distance_raw_cm"]]
    assert 0 < len(measured) < len(frames)  # the glitchy approach has frames without one
    fired = [r for r in frames if r["event"]]
    assert len(by_topic["/avoidctl/events"]) == len(fired) > 0
    for (_s, _c, message, decoded), r in zip(by_topic["/avoidctl/events"], fired, strict=True):
        event = json.loads(decoded.data)
        assert (event["frame"], event["time_s"]) == (int(r["frame"]), float(r["time_s"]))
        assert event["kind"] == {"avoid": "avoidance", "masked": "masked"}[r["event"]]
        assert event["details"]["motion"] == r["motion"]
        assert message.log_time == start_ns + round(float(r["time_s"]) * 1e9)
    for topic, entries in by_topic.items():
        if topic == "/avoidctl/events":
            continue
        expected = measured if topic == "/avoidctl/range" else frames
        assert len(entries) == len(expected), topic
        for (schema, channel, message, decoded), r in zip(entries, expected, strict=True):
            assert (schema.name, schema.encoding) == (TYPES[topic], "ros2msg")
            assert channel.message_encoding == "cdr"
            t_ns = start_ns + round(float(r["time_s"]) * 1e9)
            assert message.log_time == message.publish_time == t_ns
            if topic == "/avoidctl/range":
                metres = range_metres(float(r["distance_cm"]), clamp_cm)
                assert decoded.range == np.float32(metres)
                assert float(r["distance_cm"]) <= clamp_cm[1] or decoded.range == math.inf
                assert decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec == t_ns
            elif topic == "/avoidctl/dislike":
                assert decoded.data == float(r["s"])
            elif topic == "/avoidctl/momentary":
                assert decoded.data == float(r["n"])
            elif topic == "/avoidctl/phase":
                assert decoded.data == r["phase"]
            else:
                assert decoded.name == JOINTS
                degrees = [float(r[f"target_j{j}"]) for j in range(1, 7)]
                assert list(decoded.position) == [math.radians(x) for x in degrees]


@pytest.mark.parametrize(
    ("args", "ros_distro", "variance"),
    [
        ([], None, True),  # Jazzy's layouts by default
        (["--ros2-distro", "humble"], "jazzy", False),  # the option over the environment
        ([], "iron", True),  # a sourced ROS 2's ROS_DISTRO: Iron's Range has variance
    ],
    ids=["default", "option", "ROS_DISTRO"],
)
def test_mcap_holds_every_frame_of_a_replay(
    tmp_path: Path,
    frame_log: Path,
    monkeypatch: pytest.MonkeyPatch,
    args: list[str],
    ros_distro: str | None,
    variance: bool,
) -> None:
    if ros_distro is None:
        monkeypatch.delenv("ROS_DISTRO", raising=False)
    else:
        monkeypatch.setenv("ROS_DISTRO", ros_distro)
    out = tmp_path / "run.mcap"
    done = run_cli("export", str(frame_log), "--format", "mcap", "--out", str(out), *args)
    assert done.returncode == 0, done.stderr
    frames = rows(frame_log)
    assert f"{len(frames)} frames" in done.stdout
    by_topic = _decoded(out)
    _check(frames, by_topic, start_ns=0)  # a replay's log has no wall-clock time
    assert {r["phase"] for r in frames} >= {"idle", "endurance", "avoidance"}
    ranges = [e[3].range for e in by_topic["/avoidctl/range"]]
    assert math.inf in ranges and np.float32(0.02) in ranges  # nobody; touching as min_range
    schema, _channel, _message, first = by_topic["/avoidctl/range"][0]
    assert (first.min_range, first.max_range) == (np.float32(0.02), np.float32(4.5))
    # the Range schema the file holds, and so each message decoded by it, has variance
    # only in Jazzy's layout; Humble's CDR is 4 bytes shorter (52: the encapsulation, the
    # stamp, "avoidctl_sensor", radiation_type padded to 4, four float32)
    assert (b"float32 variance\n" in schema.data) is variance
    assert all(hasattr(e[3], "variance") is variance for e in by_topic["/avoidctl/range"])
    assert {len(e[2].data) for e in by_topic["/avoidctl/range"]} == {56 if variance else 52}
    assert not list(tmp_path.glob("*.partial"))


def test_mcap_of_a_run_log_has_its_wall_clock_and_clamp(tmp_path: Path, frame_log: Path) -> None:
    """A run's sidecar gives the first frame's wall-clock time and the profile's clamp."""
    log = tmp_path / "run.csv"
    log.write_bytes(frame_log.read_bytes())
    start_s = 1_797_280_945.25
    sidecar = {"first_frame_unix_s": start_s, "profile": {"clamp": {"min_cm": 3, "max_cm": 300}}}
    log.with_suffix(".run.json").write_text(json.dumps(sidecar))
    out = tmp_path / "run.mcap"
    assert run_cli("export", str(log), "--out", str(out)).returncode == 0  # mcap by default
    by_topic = _decoded(out)
    _check(rows(log), by_topic, start_ns=round(start_s * 1e9), clamp_cm=(3.0, 300.0))
    first = by_topic["/avoidctl/range"][0][3]
    assert (first.min_range, first.max_range) == (np.float32(0.03), np.float32(3.0))


def test_dds_types_encode_as_the_ros2msg_schemas() -> None:
    """What a run publishes over DDS is, byte for byte, what the MCAP file holds: the DDS
    types and the ros2msg definitions describe one layout."""
    pytest.importorskip("cyclonedds")
    from mcap_ros2._dynamic import serialize_dynamic

    from avoidctl.devices.ros2.messages import from_dict, ros_types

    values = FrameValues(
        1_797_280_945_123_456_789, 31.5, 1.25, 0.5, "endurance", (1, -2, 3, 4, 5, 6)
    )
    for distro in (DISTROS["humble"], DISTROS["jazzy"]):
        kinds = ros_types(distro)
        for topic, message in messages(values, (2.0, 450.0), distro).items():
            encoded = serialize_dynamic(topic.type, topic.definition)[topic.type](message)
            assert bytes(encoded) == from_dict(kinds[topic.type], message).serialize()
        assert {t.name for t in distro.topics} == set(TYPES) - {"/avoidctl/events"}


def test_csv_export_is_the_log_as_read(
    tmp_path: Path, frame_log: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("ROS_DISTRO", "noetic")  # a ROS 1 release: no matter to a CSV
    out = tmp_path / "copy.csv"
    done = run_cli("export", str(frame_log), "--format", "csv", "--out", str(out))
    assert done.returncode == 0, done.stderr
    with frame_log.open() as a, out.open() as b:
        assert next(csv.reader(a)) == next(csv.reader(b))
    assert rows(out) == rows(frame_log)


def test_export_mistakes_are_named(tmp_path: Path, frame_log: Path) -> None:
    out = tmp_path / "out.mcap"
    distance_log = EXAMPLES / "friend_hand_stays.csv"
    done = run_cli("export", str(distance_log), "--out", str(out))
    assert done.returncode == 2 and "not a frame log" in done.stderr
    assert "replay LOG --out" in done.stderr
    broken = tmp_path / "broken.csv"
    lines = frame_log.read_text().splitlines()
    cells = lines[3].split(",")
    cells[1] = "soon"  # time_s
    broken.write_text("\n".join([*lines[:3], ",".join(cells), *lines[4:]]) + "\n")
    done = run_cli("export", str(broken), "--out", str(out))
    assert done.returncode == 2, done.stderr
    assert f"{broken}:4: time_s: expected a number, not 'soon'" in done.stderr
    assert not out.exists() and not list(tmp_path.glob("*.partial"))
    torn = tmp_path / "torn.csv"  # a run killed mid-line: its last row cut short
    torn.write_text("\n".join([*lines[:3], ",".join(lines[3].split(",")[:18])]) + "\n")
    done = run_cli("export", str(torn), "--out", str(out))
    assert done.returncode == 2 and f"{torn}:4: the row has 18 of the header's" in done.stderr
    assert not out.exists()
    done = run_cli("export", str(frame_log), "--format", "csv", "--out", str(frame_log))
    assert done.returncode == 2 and "is the input log frames.csv" in done.stderr
    done = run_cli("export", str(tmp_path / "none.csv"), "--out", str(out))
    assert done.returncode == 2 and "no such file" in done.stderr
    assert "Traceback" not in done.stderr
    done = run_cli("export", str(frame_log), "--out", str(out), "--ros2-distro", "hydrogen")
    assert done.returncode == 2 and "--ros2-distro: 'hydrogen' is not a ROS 2" in done.stderr
    assert "humble" in done.stderr and "jazzy" in done.stderr
    csv_out = ["--format", "csv", "--out", str(tmp_path / "out.csv")]
    done = run_cli("export", str(frame_log), *csv_out, "--ros2-distro", "humble")
    assert done.returncode == 2 and "--ros2-distro is for --format mcap" in done.stderr
    assert not out.exists() and not (tmp_path / "out.csv").exists()


def test_without_mcap_it_says_what_to_install(tmp_path: Path, frame_log: Path) -> None:
    """As where the mcap extra is not installed: mcap_ros2 cannot be imported."""
    hide = "import sys; sys.modules['mcap_ros2'] = None; from avoidctl.cli import main; main()"
    out = tmp_path / "run.mcap"
    proc = subprocess.run(
        [sys.executable, "-c", hide, "export", str(frame_log), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    assert "pip install 'avoidctl[mcap]'" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


# offered_qos_profiles as rosbag2 writes it (yaml-cpp's dump of its QoS vector): the
# run's publishers, reliable, volatile, keep last 10, no deadline, lifespan or lease
FOREVER = "\n    sec: 9223372036\n    nsec: 854775807"
QOS_JAZZY = (
    f"- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n"
    f"  deadline:{FOREVER}\n  lifespan:{FOREVER}\n  liveliness: automatic\n"
    f"  liveliness_lease_duration:{FOREVER}\n  avoid_ros_namespace_conventions: false"
)
QOS_HUMBLE = (  # rosbag2 before Jazzy writes rmw's enum numbers
    QOS_JAZZY.replace("keep_last", "1")
    .replace("reliable", "1")
    .replace("volatile", "2")
    .replace("automatic", "1")
)


@pytest.mark.parametrize(("distro", "qos"), [("jazzy", QOS_JAZZY), ("humble", QOS_HUMBLE)])
def test_mcap_is_as_rosbag2_writes_it(
    tmp_path: Path, frame_log: Path, distro: str, qos: str
) -> None:
    """One schema per type (Float64 and String serve two topics each), the QoS offered in
    each channel's metadata; and rosbags, a rosbag2 reader of its own, reads the file:
    its topics, types, QoS and every message, as mcap-ros2-support decodes them."""
    pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    out = tmp_path / "run.mcap"
    done = run_cli("export", str(frame_log), "--out", str(out), "--ros2-distro", distro)
    assert done.returncode == 0, done.stderr
    with out.open("rb") as handle:
        reader = make_reader(handle)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    assert summary is not None
    names = sorted(schema.name for schema in summary.schemas.values())
    assert names == sorted(set(TYPES.values()))
    for channel in summary.channels.values():
        assert channel.metadata == {"offered_qos_profiles": qos}, channel.topic
        assert channel.message_encoding == "cdr"
    decoded = _decoded(out)
    with Reader(out) as bag:
        topics = {c.topic: c for c in bag.connections}
        assert {t: c.msgtype for t, c in topics.items()} == TYPES
        for connection in bag.connections:
            (profile,) = connection.ext.offered_qos_profiles
            assert (profile.reliability.name, profile.durability.name) == ("RELIABLE", "VOLATILE")
            assert (profile.history.name, profile.depth) == ("KEEP_LAST", 10)
            assert connection.msgcount == len(decoded[connection.topic])
    with AnyReader([out]) as bag:
        read: dict[str, list[Any]] = defaultdict(list)
        for connection, timestamp, raw in bag.messages():
            read[connection.topic].append((timestamp, bag.deserialize(raw, connection.msgtype)))
    for topic, entries in decoded.items():
        assert [t for t, _m in read[topic]] == [e[2].log_time for e in entries], topic
    for (_t, mine), entry in zip(read["/avoidctl/range"], decoded["/avoidctl/range"], strict=True):
        assert mine.range == entry[3].range and mine.header.frame_id == "avoidctl_sensor"
    events = [json.loads(m.data) for _t, m in read["/avoidctl/events"]]
    assert [e["frame"] for e in events] == [int(r["frame"]) for r in rows(frame_log) if r["event"]]


def test_export_takes_the_ros2_release_from_the_runs_sidecar(
    tmp_path: Path, frame_log: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run made with --ros2-distro humble exports Humble's Range (no variance) without
    the option again, whatever ROS_DISTRO says; the option still wins, and says so."""
    monkeypatch.setenv("ROS_DISTRO", "jazzy")
    log = tmp_path / "run.csv"
    log.write_bytes(frame_log.read_bytes())
    log.with_suffix(".run.json").write_text(json.dumps({"ros2_distro": "humble"}))
    out = tmp_path / "run.mcap"
    done = run_cli("export", str(log), "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert not any(hasattr(e[3], "variance") for e in _decoded(out)["/avoidctl/range"])
    assert "humble's layouts (the run's, from its sidecar)" in done.stdout
    assert "note" not in done.stderr
    done = run_cli("export", str(log), "--out", str(out), "--ros2-distro", "jazzy")
    assert done.returncode == 0, done.stderr
    said = "the run met humble nodes (its sidecar): writing jazzy's layouts, as --ros2-distro says"
    assert said in done.stderr
    assert all(hasattr(e[3], "variance") for e in _decoded(out)["/avoidctl/range"])
    log.with_suffix(".run.json").write_text(json.dumps({"ros2_distro": "hydrogen"}))
    done = run_cli("export", str(log), "--out", str(out))
    assert done.returncode == 2 and "ros2_distro: 'hydrogen' is not a ROS 2" in done.stderr
    assert str(log.with_suffix(".run.json")) in done.stderr and "Traceback" not in done.stderr


def test_mcap_of_several_sensors_and_the_experimenters_events(
    tmp_path: Path, frame_log: Path
) -> None:
    """A log of two sensors (their raw columns, blank where one had none) has a Range
    topic for each, with a message where it read; the sidecar's marks, notes and
    audience changes are events at their frames, among the log's avoidances."""
    source = frame_log.read_text().splitlines()
    lines = [source[0] + ",distance_raw_cm_1,distance_raw_cm_2"]
    for i, line in enumerate(source[1:]):
        lines.append(line + ("," if i % 3 == 0 else ",500") + f",{i % 40 + 1}.5")
    log = tmp_path / "run.csv"
    log.write_text("\n".join(lines) + "\n")
    keyed = {
        "marks": [{"frame": 5, "time_s": 0.5}],
        "notes": [{"frame": 12, "time_s": 1.2, "text": "hand shook"}],
        "audience_changes": [{"frame": 60, "time_s": 6.0, "audience": 2}],
    }
    log.with_suffix(".run.json").write_text(json.dumps(keyed))
    out = tmp_path / "run.mcap"
    done = run_cli("export", str(log), "--out", str(out))
    assert done.returncode == 0, done.stderr
    decoded = _decoded(out)
    frames = rows(log)
    for k in (1, 2):
        column = [r for r in frames if r[f"distance_raw_cm_{k}"]]
        entries = decoded[f"/avoidctl/range/s{k}"]  # the profile's names: s1, s2 for a count
        assert len(entries) == len(column) > 0
        for entry, r in zip(entries, column, strict=True):
            metres = range_metres(float(r[f"distance_raw_cm_{k}"]), CLAMP_CM)
            assert entry[3].range == np.float32(metres)
            assert entry[3].header.frame_id == "avoidctl_sensor"  # the frame tf_static places
    assert math.inf in {e[3].range for e in decoded["/avoidctl/range/s1"]}  # 500 cm: nobody
    events = [json.loads(e[3].data) for e in decoded["/avoidctl/events"]]
    assert [e["frame"] for e in events] == sorted(e["frame"] for e in events)
    mine = [e for e in events if e["kind"] in ("mark", "note", "audience")]
    assert mine == [
        {"kind": "mark", "frame": 5, "time_s": 0.5, "details": {}},
        {"kind": "note", "frame": 12, "time_s": 1.2, "details": {"text": "hand shook"}},
        {"kind": "audience", "frame": 60, "time_s": 6.0, "details": {"audience": 2}},
    ]
    assert {e["kind"] for e in events} - {"mark", "note", "audience"} == {"avoidance"}
