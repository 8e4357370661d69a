"""ROS 2 over DDS, on the loopback with the real cyclonedds: a participant in the test
publishes sensor_msgs/Range into `avoidctl run --sensor ros2:/hand_range --ros2` (a real
process, the virtual myCobot) and subscribes to what it publishes, by ROS 2's DDS names,
checking every message against the frame log; as a Jazzy node, an Iron node (Range with
variance, since Iron) and a Humble node (without it), each with its `--ros2-distro`;
REP 117's infinities both ways, stale stamps refused, the audience from a latched count
and from ROS4HRI's tracked persons.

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


def _stamped(at_s: float) -> msg.Header:
    sec, nanosec = divmod(round(at_s * 1e9), 10**9)
    return msg.Header(stamp=msg.Time(sec=sec, nanosec=nanosec), frame_id="hand_sensor")


def test_range_messages_as_readings() -> None:
    """In range: the distance in cm; REP 117's +Inf: nobody there (the clamp's
    above_max_cm), -Inf: touching (0 cm), also from a fixed-distance ranger (min ==
    max); NaN, below min or above max: missing (counted as the serial sensor's no-echo);
    several since the last frame: the newest; stamped further than max_age_s from now
    (behind or ahead): stale, missing; unstamped: as it comes."""
    reader = RangeReader(nobody_cm=700.0, max_age_s=0.3)

    def at(metres: float, low: float = 0.02, high: float = 4.0, age_s: float = 0.0) -> msg.Range:
        header = _stamped(1_797_280_945.0 - age_s)
        return msg.Range(header=header, min_range=low, max_range=high, range=metres)

    now = 1_797_280_945.0
    assert reader.feed([], now) is None
    assert reader.feed([at(0.5), at(0.25, age_s=0.29)], now) == pytest.approx(25.0)
    assert reader.feed([at(math.inf)], now) == 700.0
    assert reader.feed([at(-math.inf)], now) == 0.0
    assert reader.feed([at(-math.inf, 0.5, 0.5)], now) == 0.0  # fixed-distance: detected
    for missing in (math.nan, 0.01, 4.5):
        assert not isinstance(reader.feed([at(missing)], now), float), missing
    assert reader.feed([at(0.3, 0.0, 0.0)], now) is None  # limits unset: no reading at all
    assert reader.feed([at(-1.0, -10.0, 4.0)], now) is None  # negative limits: not touching
    assert not isinstance(reader.feed([at(0.3), at(math.nan)], now), float)  # the newest
    for age_s in (3600.0, 0.31, -0.5):  # an hour old; just too old; from a clock ahead
        assert not isinstance(reader.feed([at(0.3, age_s=age_s)], now), float), age_s
    unstamped = msg.Range(min_range=0.02, max_range=4.0, range=0.4)
    assert reader.feed([unstamped], now) == pytest.approx(40.0)
    stats = reader.stats
    assert (stats.lines, stats.readings, stats.no_echo, stats.bad) == (16, 7, 4, 2)
    assert (stats.stale, stats.last_stale_age_s) == (3, -0.5)
    assert stats.last_bad == "Range limits -10..4 m"
    assert stats.as_json()["stale"] == 3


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
        header = _stamped(time.time())  # stamped now: well inside --ros2-max-age
        writer.write(range_kind(header=header, min_range=0.02, max_range=4.0, range=metres))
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
        ("iron", ["--ros2-distro", "iron"], msg.Range),  # Iron's Range has variance
        ("humble", ["--ros2-distro", "Humble"], msg.RangeWithoutVariance),
    ],
    ids=["jazzy", "iron", "humble"],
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
    skipped = json.loads(log.with_suffix(".run.json").read_text())["timing"]["skipped_deadlines"]
    assert 39 <= len(frames) + skipped <= 41  # 4 s of frames, less those a loaded machine skips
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
    # for the very first), in order, with the log's values; a Range only for a frame that
    # had a reading (none for one held or read as nobody: that is no measurement)
    ranges, targets = got.pop("rt/avoidctl/range"), got["rt/avoidctl/joint_targets"]
    for name, messages in got.items():
        assert len(frames) - 3 <= len(messages) <= len(frames), name
    assert len({len(m) for m in got.values()}) == 1
    tail = frames[-len(targets) :]
    for i, r in enumerate(tail):
        assert got["rt/avoidctl/dislike"][i].data == float(r["s"])
        assert got["rt/avoidctl/momentary"][i].data == float(r["n"])
        assert got["rt/avoidctl/phase"][i].data == r["phase"]
        assert targets[i].name == list(JOINT_NAMES)  # test_mcap says what they are
        degrees = [float(r[f"target_j{j}"]) for j in range(1, 7)]
        assert targets[i].position == pytest.approx([math.radians(x) for x in degrees], abs=1e-12)
    stamped = {(t.header.stamp.sec, t.header.stamp.nanosec): i for i, t in enumerate(targets)}
    at = [stamped[(m.header.stamp.sec, m.header.stamp.nanosec)] for m in ranges]
    assert at == [i for i, r in enumerate(tail) if r["distance_raw_cm"]][-len(ranges) :]
    assert len(ranges) >= sum(1 for r in tail if r["distance_raw_cm"]) - 3
    for m, i in zip(ranges, at, strict=True):
        assert m.range == np.float32(float(tail[i]["distance_cm"]) / 100)
        assert (m.min_range, m.max_range) == (np.float32(0.02), np.float32(4.5))
        assert m.header.frame_id == "avoidctl_sensor"
    # stamps: the frames' measured times on the wall clock, a frame apart as in the log
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in targets]
    times = [float(r["time_s"]) for r in tail]
    for stamp, t in zip(stamps, times, strict=True):
        assert stamp - stamps[0] == pytest.approx(t - times[0], abs=1e-6)
    assert abs(stamps[0] - time.time()) < 60
    sidecar = json.loads(log.with_suffix(".run.json").read_text())
    assert (sidecar["ros2_distro"], sidecar["ros2_max_age_s"]) == (distro, 0.3)
    assert sidecar["sensor"]["readings"] > 10 and "not used" not in err  # none used was stale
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


def _run_on_range_topic(
    tmp_path: Path, domain: int, cobot: VirtualMyCobot, *args: str
) -> tuple[subprocess.Popen[str], Path]:
    log = tmp_path / "run.csv"
    common = ["--ros2-domain", str(domain), "--set", "missing_reading.hold_s=0.3"]
    return start_run("ros2:/hand_range", cobot.path, log, *common, *args), log


def test_rep117_infinities_in_and_out(tmp_path: Path, domain: int, cobot: VirtualMyCobot) -> None:
    """-Inf in (a detection too close to measure) is a hand touching, +Inf nobody there;
    out, touching is min_range (Range.msg: a consumer discards a range below it) and
    nobody +Inf, never 7 m past max_range."""
    dds = participant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    writer = DataWriter(dds, Topic(dds, "rt/hand_range", msg.Range), qos=qos)
    reader = _reader(domain, "rt/avoidctl/range", msg.Range)
    proc, log = _run_on_range_topic(tmp_path, domain, cobot, "--ros2", "--duration", "3")
    got: list[msg.Range] = []
    while proc.poll() is None:
        metres = -math.inf if len(rows(log)) < 15 else math.inf
        writer.write(
            msg.Range(header=_stamped(time.time()), min_range=0.02, max_range=4.0, range=metres)
        )
        got += _taken(reader, msg.Range)
        time.sleep(0.05)
    code, _out, err = finish(proc)
    got += _taken(reader, msg.Range)
    assert code == 0, err
    frames = rows(log)
    raw = {r["distance_raw_cm"] for r in frames}
    assert raw - {""} == {"0.0", "700.0"}  # touching and nobody, both readings
    touching = [r for r in frames if r["distance_raw_cm"] == "0.0"]
    assert {r["distance_cm"] for r in touching} == {"0.0"}  # the clamp's below_min_cm
    assert "avoidance" in {r["phase"] for r in frames}  # a hand touching is felt
    published = {float(m.range) for m in got}
    assert published == {float(np.float32(0.02)), math.inf}


def test_a_stale_stamp_is_refused(tmp_path: Path, domain: int, cobot: VirtualMyCobot) -> None:
    """Range messages stamped an hour ago never drive the arm: each is counted stale in
    the sidecar, said once on stderr (not per frame), and the sensor is lost for it, the
    arm at neutral."""
    dds = participant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    writer = DataWriter(dds, Topic(dds, "rt/hand_range", msg.Range), qos=qos)
    proc, log = _run_on_range_topic(
        tmp_path, domain, cobot, "--duration", "20", "--set", "sensor.lost_after_s=2"
    )
    while proc.poll() is None:
        old = _stamped(time.time() - 3600)
        writer.write(msg.Range(header=old, min_range=0.02, max_range=4.0, range=0.1))
        time.sleep(0.05)
    code, _out, err = finish(proc)
    assert code == 3, err
    assert err.count("--ros2-max-age 0.3 s: not used") == 1  # once, however many came
    assert "its messages are stamped 3600" in err  # why the sensor is lost
    frames = rows(log)
    assert frames and not any(r["distance_raw_cm"] for r in frames)
    assert {r["phase"] for r in frames} == {"idle"}
    sensor = json.loads(log.with_suffix(".run.json").read_text())["sensor"]
    assert sensor["stale"] > len(frames) / 2 and sensor["readings"] == 0  # one a frame
    assert 3599 < sensor["last_stale_age_s"] < 3700
    assert_arm_safe(cobot)


@pytest.mark.parametrize(
    ("topic", "latched"),
    [("/avoidctl/audience", True), ("/humans/persons/tracked", False)],
    ids=["latched-count", "ros4hri"],
)
def test_the_audience_from_a_latched_count_and_from_ros4hri(
    tmp_path: Path, domain: int, cobot: VirtualMyCobot, topic: str, latched: bool
) -> None:
    """A std_msgs/UInt8 count published latched (transient local, as `ros2 topic pub
    --qos-durability transient_local` does) before the run starts is the audience from
    the first frame; ROS4HRI's /humans/persons/tracked (hri_msgs/IdsList, from a
    volatile publisher) is as many as it lists."""
    from cyclonedds.core import Policy as P

    from avoidctl.devices.virtual.arduino import VirtualArduino
    from harness import hand_at

    dds = participant(domain)
    durability = P.Durability.TransientLocal if latched else P.Durability.Volatile
    qos = Qos(P.Reliability.Reliable(duration(seconds=1)), durability, P.History.KeepLast(1))
    kind = msg.UInt8 if latched else msg.IdsList
    writer = DataWriter(dds, Topic(dds, "rt" + topic, kind), qos=qos)
    message = msg.UInt8(data=3) if latched else msg.IdsList(ids=["anna", "ben", "chloe"])
    if latched:
        writer.write(message)  # once, before the run
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(3.0), noise=False) as sensor:
        args = ["--audience", f"ros2:{topic}", "--ros2-domain", str(domain), "--duration", "3"]
        proc = start_run(sensor.path, cobot.path, log, "-r", "stranger", *args)
        while proc.poll() is None:
            if not latched:
                writer.write(msg.IdsList(header=_stamped(time.time()), ids=message.ids))
            time.sleep(0.1)
        code, _out, err = finish(proc)
    assert code == 0, err
    watching = [int(r["audience"]) for r in rows(log)]
    assert len(watching) > 20
    if latched:
        assert set(watching) == {3}  # from the very first frame
    else:
        assert set(watching[watching.index(3) :]) == {3} and watching[-1] == 3
    said = "hri_msgs/IdsList: the people it lists" if not latched else "std_msgs/UInt8"
    assert f"the audience from {topic} ({said})" in err
