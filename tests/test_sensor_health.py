"""A run never goes on blind: the sensor's first lines are checked against the profile
before the arm is touched, a sensor that goes quiet is shown stale and then ends the run
(exit 3, the arm to neutral), ROS 2 sources say what the domain has instead of a
message, and a calibration unlike any HC-SR04's is refused in run and replay as in
calibrate. Each against the virtual Arduino's faults (``sim arduino --fault``)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest

from avoidctl.config.sensors import SensorTimeouts
from avoidctl.devices.sensor import LineStats, line_check
from avoidctl.devices.virtual.arduino import VirtualArduino, apply_fault
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.live.sensor_watch import SilenceWatch
from conftest import EXAMPLES, run_cli
from harness import assert_arm_safe, finish, hand_at, rows, start_run, wait_rows


def test_first_lines_against_the_declared_sensors() -> None:
    port = "/dev/ttyACM0"
    assert line_check(["3.4", "30.0", "31.2", "none"], 1, port, 0.3).ok
    # the first line may be cut by the port's opening: it is not judged
    assert line_check([".0", "30.0,none,87.0", "30.1,none,87.0"], 3, port, 0.2).ok
    three = line_check(["0", "30.0,none,87.0", "30.1,none,88.0", "x"], 1, port, 0.2)
    assert not three.ok and "sends 3 values a line ('30.0,none,87.0')" in three.result
    assert "the profile declares 1" in three.result and three.fix.endswith("sensors: {count: 3}")
    one = line_check(["30", "30.0", "30.1"], 3, port, 0.2)
    assert not one.ok and "remove the profile's sensors section" in one.fix
    garbage = line_check(["\x13\x99", "Ω≈ç", "%%%"], 1, port, 0.3)
    assert not garbage.ok and "none a reading" in garbage.result and "baud" in garbage.fix
    silent = line_check([], 1, port, 5.0)
    assert not silent.ok and "sent nothing in 5.0 s" in silent.result


def test_the_watch_goes_stale_fresh_and_lost_on_the_profiles_times() -> None:
    watch = SilenceWatch(SensorTimeouts(stale_after_s=1.0, lost_after_s=3.0))
    stats = LineStats()

    def at(time_s: float) -> str | None:
        return watch.frame(time_s, round(time_s * 10) + 1, stats, lambda: "no line on P")

    stats.readings = 1
    assert at(0.0) is None
    assert [at(t / 10) for t in range(1, 10)] == [None] * 9  # under a second: a gap
    assert at(1.0) == "stale" and watch.stale
    assert at(1.5) is None  # said once
    stats.no_echo = 1  # no echo is a reading: nobody there, and the sensor alive
    assert at(1.6) == "fresh" and not watch.stale
    stats.bad = 7  # lines that do not parse are no readings
    stats.last_bad = "garbage"
    assert at(2.6) == "stale"
    assert at(4.7) == "lost"
    assert [e["event"] for e in watch.events] == [
        "sensor stale",
        "sensor fresh",
        "sensor stale",
        "sensor lost",
    ]
    assert watch.events[-1]["quiet_s"] == pytest.approx(3.1)
    assert watch.events[-1]["why"] == "7 lines, none a reading (the last: 'garbage')"
    assert watch.events[0]["why"] == "no line on P"


def test_timeouts_are_checked() -> None:
    with pytest.raises(ValueError, match="must be longer than stale_after_s"):
        SensorTimeouts(stale_after_s=2.0, lost_after_s=2.0)


def _start(sensor: VirtualArduino, arm: VirtualMyCobot, log: Path, *args: str) -> Any:
    return start_run(sensor.path, arm.path, log, *args)


@pytest.mark.parametrize(
    ("fault", "args", "code", "words"),
    [
        ("count:3", [], 2, ["sends 3 values a line", "add to the profile: sensors: {count: 3}"]),
        ("garbage", [], 2, ["none a reading", "--sensor-baud"]),
        ("silent-after:0", ["--set", "sensor.lost_after_s=1.5"], 3, ["sent nothing in 1.5 s"]),
    ],
    ids=["count", "garbage", "silent"],
)
def test_a_sensor_the_profile_cannot_read_stops_the_run_before_the_arm_moves(
    tmp_path: Path, arm: VirtualMyCobot, fault: str, args: list[str], code: int, words: list[str]
) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(30.0)) as sensor:
        apply_fault(sensor, fault)
        got, _out, err = finish(_start(sensor, arm, log, "--duration", "5", *args))
    assert got == code, err
    for word in words:
        assert word in err, err
    assert "Traceback" not in err
    assert arm.commands() == []  # not even powered on
    assert not log.exists() and not log.with_suffix(".run.json").exists()


def test_a_profile_of_three_sensors_on_a_one_sensor_arduino(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    profile = tmp_path / "three.yaml"
    text = (EXAMPLES.parent / "personalities" / "default.yaml").read_text()
    profile.write_text(text.replace("name: default", "name: three") + "sensors:\n  count: 3\n")
    log = tmp_path / "run.csv"
    # a hand held from the first line: hand_at's opening frames of no one would be the
    # line quoted whenever the command starts within their half second
    with VirtualArduino([30.0]) as sensor:
        got, _out, err = finish(_start(sensor, arm, log, "--profile", str(profile)))
    assert got == 2, err
    assert "sends 1 value a line ('30.0')" in err and "the profile declares 3" in err
    assert "remove the profile's sensors section" in err and arm.commands() == []


def _events(log: Path) -> list[dict[str, Any]]:
    side = json.loads(log.with_suffix(".run.json").read_text())
    events: list[dict[str, Any]] = side["sensor_events"]
    return events


@pytest.mark.parametrize("quiet", ["silent", "garbage"])
def test_a_sensor_that_goes_quiet_mid_run_is_stale_then_lost(
    tmp_path: Path, arm: VirtualMyCobot, quiet: str
) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(30.0)) as sensor:
        proc = _start(sensor, arm, log, "--duration", "30", "--set", "sensor.lost_after_s=2.5")
        wait_rows(log, 20)
        if quiet == "silent":
            apply_fault(sensor, "silent-after:0")
        else:
            sensor.garbage = True
        code, out, err = finish(proc)
    assert code == 3, err
    assert "sent no reading for" in err and "the arm goes to neutral" in err
    assert_arm_safe(arm)  # halted, back at neutral, held
    events = _events(log)
    assert [e["event"] for e in events] == ["sensor stale", "sensor lost"]
    assert 1.0 <= events[0]["quiet_s"] < 2.5 <= events[1]["quiet_s"]
    why = "no line on" if quiet == "silent" else "none a reading"
    assert all(why in e["why"] for e in events)
    assert "sensor stale: no reading for" in out  # shown while it ran
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 3 and side["end_reason"].startswith("sensor lost")
    frames = rows(log)
    assert len(frames) == side["frames"] and int(frames[-1]["frame"]) == events[1]["frame"]


def test_a_stall_shorter_than_lost_is_stale_then_fresh(tmp_path: Path, arm: VirtualMyCobot) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = _start(sensor, arm, log, "--duration", "6")
        wait_rows(log, 20)
        sensor.stall(2.0)
        code, _out, err = finish(proc)
    assert code == 0, err
    events = _events(log)
    assert [e["event"] for e in events] == ["sensor stale", "sensor fresh"]
    assert 1.0 <= events[1]["quiet_s"] <= 3.0


@pytest.mark.parametrize("spec", ["count:0", "silent-after:x", "noise", "count:"])
def test_sim_arduino_names_a_fault_it_does_not_know(spec: str) -> None:
    result = run_cli("sim", "arduino", "--fault", spec)
    assert result.returncode == 2 and "silent-after:S|garbage|count:N" in result.stderr


def _calibration(folder: Path, scale: float, offset_cm: float) -> Path:
    path = folder / "odd.json"
    path.write_text(json.dumps({"scale": scale, "offset_cm": offset_cm}))
    return path


def test_an_implausible_calibration_is_refused_by_run_unless_forced(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    odd = str(_calibration(tmp_path, 1000.0, 5000.0))
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(30.0)) as sensor:
        code, _out, err = finish(_start(sensor, arm, log, "--calibration", odd))
        assert code == 2, err
        assert "scale: 1000 is outside 0.8..1.25" in err and "offset_cm: +5000 cm" in err
        assert "--force-calibration" in err and arm.commands() == [] and not log.exists()
        proc = _start(
            sensor, arm, log, "--calibration", odd, "--force-calibration", "--duration", "1"
        )
        code, _out, err = finish(proc)
    assert code == 0, err
    assert "warning: " in err and "used all the same (--force-calibration)" in err
    recorded = json.loads(log.with_suffix(".run.json").read_text())["calibration"]
    assert recorded["scale"] == 1000.0 and len(recorded["forced"]) == 2
    assert {float(r["distance_cm"]) for r in rows(log)} == {700.0}  # as applied: far off


def test_replay_says_which_calibration_it_applies_and_refuses_an_odd_one(tmp_path: Path) -> None:
    log = EXAMPLES / "friend_hand_stays.csv"
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"scale": 1.02, "offset_cm": -0.5}))
    done = run_cli("replay", str(log), "-r", "friend", "--calibration", str(good), "--json")
    assert done.returncode == 0, done.stderr
    said = f"sensor calibration applied: {good} (distance = 1.02 * raw - 0.5 cm)"
    assert said in done.stderr
    odd = str(_calibration(tmp_path, 0.5, 0.0))
    refused = run_cli("replay", str(log), "-r", "friend", "--calibration", odd)
    assert refused.returncode == 2 and "scale: 0.5 is outside" in refused.stderr
    forced = run_cli(
        "replay", str(log), "-r", "friend", "--calibration", odd, "--force-calibration"
    )
    assert forced.returncode == 0, forced.stderr
    assert "applied all the same (--force-calibration)" in forced.stderr
    plain = run_cli("replay", str(log), "-r", "friend", "--json")
    assert "calibration" not in plain.stderr


def test_a_ros2_source_says_what_the_domain_has_instead(domain: int) -> None:
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    from avoidctl.devices.ros2 import messages as msg
    from avoidctl.devices.ros2.dds import participant
    from avoidctl.devices.ros2.source import Ros2Range
    from avoidctl.records.ros2_topics import DISTROS

    source = Ros2Range("ros2:/hand_range", domain, DISTROS["jazzy"])
    source.open()
    assert source.silence() == "no publisher on /hand_range"
    dds = participant(domain)
    humble = DataWriter(dds, Topic(dds, "rt/hand_range", msg.RangeWithoutVariance))
    _until(lambda: "another layout" in source.silence(), source.silence)
    assert "--ros2-distro" in source.silence()
    other = Ros2Range("ros2:/count", domain, DISTROS["jazzy"])
    other.open()
    counts = DataWriter(dds, Topic(dds, "rt/count", msg.UInt8))
    _until(lambda: "std_msgs/UInt8" in other.silence(), other.silence)
    assert other.silence() == (
        "a publisher of std_msgs/UInt8 on /count, not of jazzy's sensor_msgs/Range"
    )
    humble.write(msg.RangeWithoutVariance(range=0.3, max_range=4.0))
    counts.write(msg.UInt8(data=1))
    assert not source.first_contact(0.5).ok  # neither can be read as the run's Range
    jazzy = DataWriter(dds, Topic(dds, "rt/hand_range", msg.Range))
    _until(lambda: source.silence() == "1 publisher(s) of it, silent", source.silence)
    jazzy.write(msg.Range(range=0.3, max_range=4.0))
    assert source.first_contact(5.0).ok


def _until(condition: Any, what: Any, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, what()
        time.sleep(0.05)


def test_a_run_on_a_topic_nobody_publishes_ends_before_the_arm_moves(
    tmp_path: Path, domain: int, arm: VirtualMyCobot
) -> None:
    log = tmp_path / "run.csv"
    args = ["--ros2-domain", str(domain), "--set", "sensor.lost_after_s=2"]
    code, _out, err = finish(start_run("ros2:/nobody", arm.path, log, *args))
    assert code == 3, err
    assert "no Range message on /nobody in 2 s: no publisher on /nobody" in err
    assert arm.commands() == [] and not log.exists()


def test_a_ros2_publisher_that_stops_is_stale_then_lost(
    tmp_path: Path, domain: int, arm: VirtualMyCobot
) -> None:
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    from avoidctl.devices.ros2 import messages as msg
    from avoidctl.devices.ros2.dds import participant

    dds = participant(domain)
    writer = DataWriter(dds, Topic(dds, "rt/hand_range", msg.Range))
    log = tmp_path / "run.csv"
    args = ["--ros2-domain", str(domain), "--set", "sensor.lost_after_s=2", "--duration", "30"]
    proc = start_run("ros2:/hand_range", arm.path, log, *args)
    while proc.poll() is None and len(rows(log)) < 20:  # a hand at 30 cm, then silence
        writer.write(msg.Range(min_range=0.02, max_range=4.0, range=0.3))
        time.sleep(0.05)
    code, _out, err = finish(proc)
    assert code == 3, err
    assert "sent no reading for" in err
    events = _events(log)
    assert [e["event"] for e in events] == ["sensor stale", "sensor lost"]
    assert events[-1]["why"] == "1 publisher(s) of it, silent"
    assert_arm_safe(arm)


def test_one_port_for_sensor_and_arm_is_refused(tmp_path: Path) -> None:
    with VirtualArduino(hand_at(30.0)) as sensor:
        code, _out, err = finish(start_run(sensor.path, sensor.path, tmp_path / "run.csv"))
    assert code == 2 and "--sensor and --arm are the same port" in err
