"""The real sketches of firmware/ in the loop: each built for the UNO and run on a
simulated ATmega328P (firmware/sim/harness.c on simavr) with simulated HC-SR04s (and
hcsr04_ir's Sharp) on its pins. Readings, ping intervals and the serial commands are
measured in simulated time (the harness's fast mode and its events); one `avoidctl run`
goes against the sketch in real time, and one against `avoidctl sim firmware`.

They need Debian's AVR toolchain and simavr, which pip cannot install: without them they
skip, naming the packages, unless AVOIDCTL_REQUIRE_FIRMWARE=1 (as .ci/run sets), then
they fail.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from itertools import pairwise
from pathlib import Path

import pytest
import serial

from avoidctl.devices.virtual.firmware import (
    Built,
    Event,
    Firmware,
    Seen,
    Sketch,
    build,
    missing_tools,
)
from conftest import run_cli
from harness import finish, hand_at, rows, start_run, wait_rows

# (sketch, hcsr04_multi's SENSOR_COUNT): the multi sketch with one module and with three
VARIANTS = [("hcsr04", None), ("hcsr04_ir", None), ("hcsr04_multi", 1), ("hcsr04_multi", 3)]
IDS = ["hcsr04", "hcsr04_ir", "multi-1", "multi-3"]
DISTANCES = [2.0, 10.0, 23.4, 100.0, 250.0, 400.0, 450.0]
SHARP_DISTANCES = [10.0, 15.0, 25.0, 40.0, 60.0, 75.0]  # the GP2Y0A21's 10-80 cm
SHARP_CM = 30.0  # what the Sharp sees while the HC-SR04s are measured
SECOND_US = 1_000_000.0


def within(text: str, cm: float) -> bool:
    """A reading as the sketch prints it is ``cm`` within 1 % + 0.5 cm."""
    return text != "none" and abs(float(text) - cm) <= 0.01 * cm + 0.5


@pytest.fixture(scope="session")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where the builds go: one folder for every pytest-xdist worker of the session (their
    own folders are side by side), so each sketch is built once, under a lock."""
    missing = missing_tools()
    if missing:
        if os.environ.get("AVOIDCTL_REQUIRE_FIRMWARE") == "1":
            pytest.fail(missing)
        pytest.skip(missing)
    base = tmp_path_factory.getbasetemp()
    return (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "cache"


def built(cache: Path, name: str, sensors: int | None = None) -> Built:
    return build(Sketch.named(name, sensors), cache / "firmware")


class Bench:
    """A sketch in the harness's fast mode: what its sensors see, and its events."""

    def __init__(self, firmware: Firmware) -> None:
        self.firmware = firmware
        self.count = firmware.built.sketch.count

    def until(self, wanted: Callable[[Event], bool]) -> list[Event]:
        """The events up to the first one ``wanted``, that one last."""
        events = [self.firmware.next_event()]
        while not wanted(events[-1]):
            events.append(self.firmware.next_event())
        return events

    def next_line(self) -> Event:
        return self.until(lambda e: e.kind == "line")[-1]

    def lines_seeing(self, values: Sequence[Seen], n: int = 2) -> list[list[str]]:
        """The values of ``n`` lines printed once the sensors see ``values`` (the first
        line after the change is left out: its frame may have pinged before)."""
        self.firmware.see(values)
        self.until(lambda e: e.kind == "set" and e.text != "")
        self.next_line()
        return [self.next_line().text.split(",") for _ in range(n)]

    def received(self, command: bytes) -> float:
        """When the UART received the byte ``command`` (written to the pty)."""
        return self.until(lambda e: e.kind == "rx" and e.text == str(command[0]))[-1].time_us

    def run_for(self, us: float) -> list[Event]:
        """The events of the next ``us`` of simulated time."""
        events: list[Event] = []
        start: float | None = None
        while True:
            self.firmware.probe()
            *before, probe = self.until(lambda e: e.kind == "set" and e.text == "")
            events += before
            start = probe.time_us if start is None else start
            if probe.time_us - start >= us:
                return events
            time.sleep(0.02)


@pytest.fixture
def bench(cache: Path, request: pytest.FixtureRequest) -> Iterator[Bench]:
    """The variant named by the test's ``variant`` parameter, run fast with events."""
    name, sensors = request.param
    with Firmware(built(cache, name, sensors), fast=True, events=True) as firmware:
        yield Bench(firmware)


def seen_by_each(bench: Bench, cm: Seen) -> list[Seen]:
    """``cm`` for every HC-SR04, and the Sharp at SHARP_CM."""
    sketch = bench.firmware.built.sketch
    return [cm] * len(sketch.sonars) + [SHARP_CM] * sketch.ir


@pytest.mark.parametrize("bench", VARIANTS, ids=IDS, indirect=True)
def test_distances_from_2_to_450_cm_within_1_percent(bench: Bench) -> None:
    """Each module its own distance (multi: shifted along the list, so a mix-up of
    sensors shows), the Sharp at SHARP_CM. And no bias of the sketch's own: the echoes
    are exact here, so from 100 cm on (where the print's 0.1 cm is small) the readings
    are on average within 0.2 % of the distance (pulseIn's loop count read 0.6 % short)."""
    sonars = len(bench.firmware.built.sketch.sonars)
    wrong = []
    errors = []
    for i in range(len(DISTANCES)):
        wanted = [DISTANCES[(i + k) % len(DISTANCES)] for k in range(sonars)]
        values = [*wanted, *([SHARP_CM] * (bench.count - sonars))]
        for line in bench.lines_seeing(values):
            print(f"set {values}: read {line}")
            assert len(line) == bench.count
            pairs = list(zip(values[:sonars], line, strict=False))
            wrong += [(cm, text) for cm, text in pairs if not within(text, cm)]
            errors += [float(text) / cm - 1 for cm, text in pairs if cm >= 100 and text != "none"]
    assert not wrong, f"(set, read) off by more than 1 % + 0.5 cm: {wrong}"
    bias = sum(errors) / len(errors)
    print(f"mean error from 100 cm on: {bias:+.3%}")
    assert abs(bias) <= 0.002


@pytest.mark.parametrize("bench", [("hcsr04_ir", None)], ids=["hcsr04_ir"], indirect=True)
def test_the_sharp_within_1_percent_and_none_past_its_range(bench: Bench) -> None:
    for cm in SHARP_DISTANCES:
        for sonar, sharp in bench.lines_seeing([50.0, cm]):
            print(f"Sharp at {cm} cm: read {sharp}")
            assert within(sonar, 50.0) and within(sharp, cm), (cm, sharp)
    for seen in (None, "dead"):
        assert {line[1] for line in bench.lines_seeing([50.0, seen])} == {"none"}


@pytest.mark.parametrize("bench", VARIANTS, ids=IDS, indirect=True)
def test_pings_at_least_60_ms_apart_per_module_and_30_ms_between_any_two(bench: Bench) -> None:
    """Measured between TRIG's rising edges over 1.5 s of simulated time, at 450 cm (the
    longest echo) and with nothing in range (the module's own 38 ms)."""
    for seen in (450.0, None):
        bench.firmware.see(seen_by_each(bench, seen))
        rises = [e for e in bench.run_for(1.5 * SECOND_US) if e.kind == "trig" and e.level]
        sensors = range(1, len(bench.firmware.built.sketch.sonars) + 1)
        per_module = {k: [e.time_us for e in rises if e.sensor == k] for k in sensors}
        gaps = {k: min(b - a for a, b in pairwise(t)) / 1000 for k, t in per_module.items()}
        every = [e.time_us for e in rises]
        closest = min(b - a for a, b in pairwise(every)) / 1000
        print(f"seeing {seen}: shortest ms between pings of each module {gaps}, of any {closest}")
        assert all(len(t) >= 10 for t in per_module.values()), "a module was hardly pinged"
        assert min(gaps.values()) >= 60.0
        assert closest >= 30.0


@pytest.mark.parametrize("bench", VARIANTS, ids=IDS, indirect=True)
def test_no_echo_and_a_dead_module_read_none(bench: Bench) -> None:
    for seen in (None, "dead"):
        lines = bench.lines_seeing([seen] * bench.count)
        assert all(value == "none" for line in lines for value in line), (seen, lines)
    if bench.count == 3:  # one of each, on its own module
        for line in bench.lines_seeing([23.4, None, "dead"]):
            assert within(line[0], 23.4) and line[1:] == ["none", "none"], line


@pytest.mark.parametrize(
    "bench", [VARIANTS[0], VARIANTS[1], VARIANTS[3]], ids=[IDS[0], IDS[1], IDS[3]], indirect=True
)
def test_serial_commands_are_answered(bench: Bench) -> None:
    """Written to the pty as pyserial writes them: 's' stops streaming (a frame under way
    still ends), 'p' gives one reading at once, 'r' resumes; hcsr04_ir's 'v' prints the
    Sharp's volts, 'd' its distance again."""
    sketch = bench.firmware.built.sketch
    expected = [50.0] * len(sketch.sonars) + [SHARP_CM] * sketch.ir
    bench.lines_seeing(expected)
    with serial.Serial(bench.firmware.path, 115200, timeout=1) as port:
        port.write(b"s")
        stopped = bench.received(b"s")
        quiet = bench.run_for(SECOND_US)
        lines = [e for e in quiet if e.kind == "line"]
        last = lines[-1].time_us if lines else stopped
        assert len(lines) <= 1 and not [e for e in quiet if e.kind == "trig" and e.time_us > last]

        port.write(b"p")
        polled = bench.received(b"p")
        polled_events = bench.run_for(SECOND_US)
        (answer,) = [e for e in polled_events if e.kind == "line"]
        assert answer.time_us - polled < 0.2 * SECOND_US  # at once: the frame's pings only
        assert all(within(t, cm) for t, cm in zip(answer.text.split(","), expected, strict=True))

        port.write(b"r")
        bench.received(b"r")
        assert len([e for e in bench.run_for(SECOND_US) if e.kind == "line"]) >= 8

        if sketch.ir:
            volts = (SHARP_CM / 27.7) ** (1 / -1.15)  # the sketch's curve, d = 27.7 V^-1.15
            port.write(b"v")
            bench.received(b"v")
            bench.next_line()
            sonar, printed = bench.next_line().text.split(",")
            assert within(sonar, 50.0) and abs(float(printed) - volts) <= 0.01, printed
            port.write(b"d")
            bench.received(b"d")
            bench.next_line()
            assert within(bench.next_line().text.split(",")[1], SHARP_CM)


def test_a_run_against_the_hcsr04_sketch_gives_the_papers_example(
    cache: Path, tmp_path: Path
) -> None:
    """`avoidctl run` (friend, medium) reading the real sketch, in real time, through
    pyserial at 115200 on the pty: a hand held at 30 cm is first avoided on the 7th
    frame with the hand there, as the paper's worked example has it."""
    log = tmp_path / "run.csv"
    with Firmware(built(cache, "hcsr04")) as sensor:
        sensor.see([400.0])
        proc = start_run(sensor.path, "none", log, "--dominance", "medium", "--duration", "4")
        wait_rows(log, 1)
        sensor.play(hand_at(30.0))  # nobody for 0.5 s, then the hand at 30 cm
        code, _out, err = finish(proc)
    assert code == 0, err
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert (side["relationship"], side["dominance"]) == ("friend", "medium")
    frames = rows(log)
    raw = [r["distance_raw_cm"] for r in frames]
    hand = next(i for i, text in enumerate(raw) if text and within(text, 30.0))
    assert all(within(text, 400.0) for text in raw[:hand] if text), raw[:hand]
    assert all(within(text, 30.0) for text in raw[hand:] if text), raw[hand:]
    avoided = [i for i, r in enumerate(frames) if r["event"] == "avoid"]
    assert avoided, "never avoided"
    assert avoided[0] - hand + 1 == 7, f"first avoidance on frame {avoided[0] - hand + 1}"


def test_sim_firmware_serves_the_sketch_on_a_pty(cache: Path, tmp_path: Path) -> None:
    """The command as a user runs it: its banner names the port; pyserial at 115200
    reads the sketch's lines there (three sensors, the side scene); Ctrl-C ends it."""
    link = tmp_path / "ttyACM-firmware"
    command = [sys.executable, "-m", "avoidctl", "sim", "firmware", "--sketch", "hcsr04_multi"]
    command += ["--sensors", "3", "--scenario", "side", "--link", str(link)]
    env = {**os.environ, "AVOIDCTL_CACHE_DIR": str(cache)}
    proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert proc.stdout is not None
        banner = proc.stdout.readline().decode()
        assert f"on a simulated ATmega328P on {link}  (avoidctl run --sensor {link} ...)" in banner
        with serial.Serial(str(link), 115200, timeout=5) as port:
            port.reset_input_buffer()
            port.readline()  # perhaps a part of a line
            lines = [port.readline().decode().strip().split(",") for _ in range(3)]
        # the side scene: the hand from 10 cm on, the wall at 400 cm
        assert all(len(line) == 3 and all(9.5 <= float(v) <= 404.5 for v in line) for line in lines)
    finally:
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert not link.exists()


def test_without_the_toolchain_one_line_names_the_packages(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # no make, gcc nor avr-gcc
    result = run_cli("sim", "firmware", cwd=tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    (line,) = result.stderr.splitlines()
    assert "avr-gcc (gcc-avr)" in line and "apt-get install" in line
    assert all(p in line for p in ("arduino-mk", "avr-libc", "simavr", "libsimavr-dev"))
    result = run_cli("sim", "firmware", "--sketch", "uno", cwd=tmp_path)
    assert result.returncode == 2 and "--sketch" in result.stderr
    assert len(result.stderr.splitlines()) == 1
