"""ROS 2 over DDS, on the loopback with the real cyclonedds: a participant in the test
publishes sensor_msgs/Range into `avoidctl run --sensor ros2:/hand_range --ros2` (a real
process, the virtual myCobot) and subscribes to what it publishes, by ROS 2's DDS names,
checking every message against the frame log; as a Jazzy node, and as a Humble node
(Range without variance) with `--ros2-distro humble`.

DDS here runs on the loopback only, without multicast (CYCLONEDDS_URI below), so the
tests need no network and never meet another machine's participants; each test has its
own domain id, so tests running side by side never meet each other's either.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("cyclonedds")

from cyclonedds.core import Policy, Qos
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from avoidctl.devices.ros2 import messages as msg
from avoidctl.devices.ros2.dds import LOOPBACK_URI, participant
from avoidctl.devices.ros2.source import RangeReader
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.records.ros2_topics import JOINT_NAMES
from conftest import run_cli
from harness import assert_arm_safe, finish, rows, start_run


def _reader(domain: int, dds_name: str, kind: type[Any]) -> DataReader[Any]:
    """A subscriber as a ROS 2 node's: the DDS topic by its own name, every message kept."""
    dds = participant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(1000))
    return DataReader(dds, Topic(dds, dds_name, kind), qos=qos)


def _taken(reader: DataReader[Any], kind: type[Any]) -> list[Any]:
    return [s for s in reader.take(N=1000) if isinstance(s, kind)]


def test_ros2_names_are_ros2s() -> None:
    """The DDS type names a ROS 2 node registers for these messages."""
    assert msg.Range.__idl_typename__ == "sensor_msgs::msg::dds_::Range_"
    assert msg.JointState.__idl_typename__ == "sensor_msgs::msg::dds_::JointState_"
    assert msg.Float64.__idl_typename__ == "std_msgs::msg::dds_::Float64_"
    assert msg.String.__idl_typename__ == "std_msgs::msg::dds_::String_"
    assert msg.UInt8.__idl_typename__ == "std_msgs::msg::dds_::UInt8_"
    assert msg.Header.__idl_typename__ == "std_msgs::msg::dds_::Header_"
    assert msg.Time.__idl_typename__ == "builtin_interfaces::msg::dds_::Time_"


def test_range_messages_as_readings() -> None:
    """In range: the distance in cm; NaN, +-inf, below min or above max: missing (counted
    as the serial sensor's no-echo); several since the last frame: the newest."""
    reader = RangeReader()

    def at(metres: float, low: float = 0.02, high: float = 4.0) -> msg.Range:
        return msg.Range(min_range=low, max_range=high, range=metres)

    assert reader.feed([]) is None
    assert reader.feed([at(0.5), at(0.25)]) == pytest.approx(25.0)
    for missing in (math.nan, math.inf, -math.inf, 0.01, 4.5):
        assert not isinstance(reader.feed([at(missing)]), float), missing
    assert reader.feed([at(0.3, 0.0, 0.0)]) is None  # limits unset: no reading at all
    assert reader.feed([at(-1.0, -10.0, 4.0)]) is None  # negative limits: not touching
    assert not isinstance(reader.feed([at(0.3), at(math.nan)]), float)  # the newest counts
    stats = reader.stats
    assert (stats.lines, stats.readings, stats.no_echo, stats.bad) == (11, 3, 6, 2)
    assert stats.last_bad == "Range limits -10..4 m"


def test_a_range_source_reads_its_releases_layout_only(domain: int) -> None:
    """A Humble node's Range (no variance) and a Jazzy node's on one topic: the source of
    each release reads its own and nothing of the other's (DDS does not match them)."""
    from avoidctl.devices.ros2.source import Ros2Range
    from avoidctl.records.ros2_topics import DISTROS

    dds = participant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    sent = {"humble": (msg.RangeWithoutVariance, 0.3), "jazzy": (msg.Range, 0.6)}
    writers = [
        (DataWriter(dds, Topic(dds, "rt/hand_range", kind), qos=qos), kind(range=m, max_range=4))
        for kind, m in sent.values()
    ]
    sources = {name: Ros2Range("ros2:/hand_range", domain, DISTROS[name]) for name in sent}
    read: dict[str, set[float | None]] = {name: set() for name in sent}
    for source in sources.values():
        source.open()
    for _ in range(20):
        for writer, message in writers:
            writer.write(message)
        time.sleep(0.05)
        for name, source in sources.items():
            read[name].add(source.read())
    assert read["humble"] - {None} == {float(np.float32(0.3)) * 100}
    assert read["jazzy"] - {None} == {float(np.float32(0.6)) * 100}


def _publish_hand(
    writer: DataWriter[Any],
    range_kind: type[msg.AnyRange],
    proc: subprocess.Popen[str],
    readers: dict[str, Any],
    log: Path,
) -> dict[str, list[Any]]:
    """Range (of ``range_kind``'s layout) at 20 Hz until the run ends: the hand at 0.3 m until
    20 frames are logged, then NaN (no reading); and what the run publishes, taken as it
    comes."""
    got: dict[str, list[Any]] = {name: [] for name in readers}
    while proc.poll() is None:
        metres = 0.3 if len(rows(log)) < 20 else math.nan
        writer.write(range_kind(min_range=0.02, max_range=4.0, range=metres))
        for name, (reader, kind) in readers.items():
            got[name] += _taken(reader, kind)
        time.sleep(0.05)
    for name, (reader, kind) in readers.items():
        got[name] += _taken(reader, kind)
    return got


@pytest.fixture
def cobot() -> Iterator[VirtualMyCobot]:
    from harness import NEUTRAL

    with VirtualMyCobot(angles=NEUTRAL) as device:
        yield device


@pytest.mark.parametrize(
    ("distro", "args", "range_kind"),
    [
        ("jazzy", [], msg.Range),  # the default, ROS_DISTRO unset
        ("humble", ["--ros2-distro", "Humble"], msg.RangeWithoutVariance),
    ],
    ids=["jazzy", "humble"],
)
def test_run_from_a_range_topic_publishes_every_frame(
    tmp_path: Path,
    domain: int,
    cobot: VirtualMyCobot,
    monkeypatch: pytest.MonkeyPatch,
    distro: str,
    args: list[str],
    range_kind: type[msg.AnyRange],
) -> None:
    """Peers of the run's release: the test's Range publisher and subscribers have its
    layout, and would read nothing of a run in the other's (see below)."""
    monkeypatch.delenv("ROS_DISTRO", raising=False)
    log = tmp_path / "run.csv"
    kinds = {
        "rt/avoidctl/range": range_kind,
        "rt/avoidctl/dislike": msg.Float64,
        "rt/avoidctl/momentary": msg.Float64,
        "rt/avoidctl/phase": msg.String,
        "rt/avoidctl/joint_targets": msg.JointState,
    }
    readers = {name: (_reader(domain, name, kind), kind) for name, kind in kinds.items()}
    dds = participant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    writer = DataWriter(dds, Topic(dds, "rt/hand_range", range_kind), qos=qos)
    proc = start_run(
        "ros2:/hand_range",
        cobot.path,
        log,
        *args,
        "--ros2",
        "--ros2-domain",
        str(domain),
        "--duration",
        "4",
        "--set",
        "missing_reading.hold_s=0.3",
    )
    got = _publish_hand(writer, range_kind, proc, readers, log)
    code, _out, err = finish(proc)
    assert code == 0, err
    assert f"publishing each frame on ROS 2 domain {domain}" in err  # it says so
    assert_arm_safe(cobot)
    frames = rows(log)
    assert 39 <= len(frames) <= 41
    # the readings: 0.3 m as float32 in cm while the hand is there; after it, each frame
    # without a reading holds the last for hold_s (3 frames), then reads as nobody there
    raw = [r["distance_raw_cm"] for r in frames]
    hand_cm = float(np.float32(0.3)) * 100
    assert {float(x) for x in raw if x} == {hand_cm}
    run, seen = 0, False
    for r in frames:
        run = 0 if r["distance_raw_cm"] else run + 1
        seen = seen or run == 0
        expected = hand_cm if seen and run <= 3 else 700.0
        assert float(r["distance_cm"]) == expected, r["frame"]
    assert sum(1 for x in raw if x) > 10 and raw[-1] == ""
    assert {"endurance", "avoidance"} <= {r["phase"] for r in frames}
    # every frame published once on each topic (all of them, unless discovery was late
    # for the very first), in order, with the log's values
    for name, messages in got.items():
        assert len(frames) - 3 <= len(messages) <= len(frames), name
    tail = frames[-len(got["rt/avoidctl/range"]) :]
    ranges, targets = got["rt/avoidctl/range"], got["rt/avoidctl/joint_targets"]
    assert len({len(m) for m in got.values()}) == 1
    for i, r in enumerate(tail):
        assert ranges[i].range == np.float32(float(r["distance_cm"]) / 100)
        assert (ranges[i].min_range, ranges[i].max_range) == (np.float32(0.02), np.float32(4.5))
        assert ranges[i].header.frame_id == "avoidctl_sensor"
        assert got["rt/avoidctl/dislike"][i].data == float(r["s"])
        assert got["rt/avoidctl/momentary"][i].data == float(r["n"])
        assert got["rt/avoidctl/phase"][i].data == r["phase"]
        assert targets[i].name == list(JOINT_NAMES)  # test_mcap says what they are
        degrees = [float(r[f"target_j{j}"]) for j in range(1, 7)]
        assert targets[i].position == pytest.approx([math.radians(x) for x in degrees], abs=1e-12)
        assert targets[i].header.stamp == ranges[i].header.stamp
    # stamps: the frames' measured times on the wall clock, a frame apart as in the log
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in ranges]
    times = [float(r["time_s"]) for r in tail]
    for stamp, t in zip(stamps, times, strict=True):
        assert stamp - stamps[0] == pytest.approx(t - times[0], abs=1e-6)
    assert abs(stamps[0] - time.time()) < 60
    assert json.loads(log.with_suffix(".run.json").read_text())["ros2_distro"] == distro
    # and the log replays as it ran
    replayed = tmp_path / "replayed.csv"
    done = run_cli("replay", str(log), "-r", "friend", "-d", "high", "--out", str(replayed))
    assert done.returncode == 0, done.stderr
    for a, b in zip(frames, rows(replayed), strict=True):
        assert (a["distance_cm"], a["s"], a["phase"]) == (b["distance_cm"], b["s"], b["phase"])


@pytest.mark.parametrize(
    ("args", "env", "named"),
    [
        (["--sensor", "ros2:/9lives"], {}, "--sensor"),
        (["--sensor", "ros2:/hand_range"], {"ROS_DOMAIN_ID": "many"}, "ROS_DOMAIN_ID"),
        (["--sensor", "ros2:/hand_range", "--ros2-domain", "300"], {}, "--ros2-domain"),
        (["--sensor", "ros2:/hand_range", "--ros2-distro", "hydrogen"], {}, "--ros2-distro"),
        (["--sensor", "loop://", "--ros2"], {"ROS_DISTRO": "noetic"}, "ROS_DISTRO"),
    ],
)
def test_ros2_mistakes_are_named(
    tmp_path: Path, args: list[str], env: dict[str, str], named: str
) -> None:
    log = tmp_path / "run.csv"
    command = [sys.executable, "-m", "avoidctl", "run", *args, "--arm", "none", "--no-live"]
    proc = subprocess.run(
        [*command, "--log", str(log), "--duration", "1"],
        env={**os.environ, "CYCLONEDDS_URI": LOOPBACK_URI, **env},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    assert named in proc.stderr and "Traceback" not in proc.stderr
    assert not log.exists()


@pytest.mark.parametrize(
    "args",
    [["--sensor", "ros2:/hand_range"], ["--sensor", "loop://", "--ros2"]],  # loop://: pyserial's
)
def test_without_cyclonedds_it_says_what_to_install(tmp_path: Path, args: list[str]) -> None:
    """As where the ros2 extra is not installed: cyclonedds cannot be imported."""
    hide = "import sys; sys.modules['cyclonedds'] = None; from avoidctl.cli import main; main()"
    log = tmp_path / "run.csv"
    proc = subprocess.run(
        [sys.executable, "-c", hide, "run", *args, "--arm", "none", "--no-live", "--log", str(log)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    assert "pip install 'avoidctl[ros2]'" in proc.stderr and "Traceback" not in proc.stderr


def test_an_audience_topic_sets_each_frames_audience(
    tmp_path: Path, domain: int, cobot: VirtualMyCobot
) -> None:
    """`run --audience ros2:/avoidctl/audience`: a person tracker's std_msgs/UInt8 count
    is the audience of the frames after it arrives, logged in every frame; a count that
    stops coming stays as it was."""
    from avoidctl.devices.virtual.arduino import VirtualArduino
    from harness import hand_at

    log = tmp_path / "run.csv"
    dds = participant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    writer = DataWriter(dds, Topic(dds, "rt/avoidctl/audience", msg.UInt8), qos=qos)
    with VirtualArduino(hand_at(3.0), noise=False) as sensor:
        proc = start_run(
            sensor.path,
            cobot.path,
            log,
            "-r",
            "stranger",
            "--set",
            "expression.enabled=true",
            "--audience",
            "ros2:/avoidctl/audience",
            "--ros2-domain",
            str(domain),
            "--duration",
            "4",
        )
        sent_zero_at = None
        while proc.poll() is None:
            logged = len(rows(log))
            if logged < 20:
                writer.write(msg.UInt8(data=2))
            elif sent_zero_at is None:
                writer.write(msg.UInt8(data=0))  # once: it holds until another comes
                sent_zero_at = logged
            time.sleep(0.05)
        code, _out, err = finish(proc)
    assert code == 0, err
    watching = [int(r["audience"]) for r in rows(log)]
    assert sent_zero_at is not None and 2 in watching
    first_two = watching.index(2)
    last_two = len(watching) - 1 - watching[::-1].index(2)
    assert set(watching[first_two : last_two + 1]) == {2}  # from the first count it holds
    assert last_two + 1 >= sent_zero_at and set(watching[last_two + 1 :]) == {0}
    assert last_two < len(watching) - 5  # the zero came, and stayed
    assert "masked" in {r["phase"] for r in rows(log)}
