"""`avoidctl export LOG --format mcap`: the frame log as ROS 2 messages in an MCAP file,
read back with the MCAP reader and decoded with mcap-ros2-support's decoder (against the
schemas the file holds), message by message against the log, in Jazzy's layouts and in
Humble's; and `--format csv`, the log as read."""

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

from avoidctl.records.ros2_topics import DISTROS, FrameValues, messages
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
}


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


def _check(frames: list[dict[str, str]], by_topic: dict[str, Any], start_ns: int) -> None:
    """Every frame once on every topic, with the log's values, at the frame's time."""
    assert set(by_topic) == set(TYPES)
    for topic, entries in by_topic.items():
        assert len(entries) == len(frames), topic
        for (schema, channel, message, decoded), r in zip(entries, frames, strict=True):
            assert (schema.name, schema.encoding) == (TYPES[topic], "ros2msg")
            assert channel.message_encoding == "cdr"
            t_ns = start_ns + round(float(r["time_s"]) * 1e9)
            assert message.log_time == message.publish_time == t_ns
            if topic == "/avoidctl/range":
                assert decoded.range == np.float32(float(r["distance_cm"]) / 100)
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
        ([], "iron", False),  # a sourced ROS 2's ROS_DISTRO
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
    _check(rows(log), by_topic, start_ns=round(start_s * 1e9))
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
        assert {t.name for t in distro.topics} == set(TYPES)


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
