"""The HC-SR04 on its Arduino, read with pyserial one frame at a time.

The Arduino streams one reading per line (the shipped sketch, or the usual third-party
formats: ``23.4``, ``23 cm``, ``Distance: 23.4 cm``, ``Ping: 23cm``; ``none`` for no
echo). With several sensors (firmware/hcsr04_multi, firmware/hcsr04_ir) a line holds one
value per sensor, in sensor order, separated by commas, semicolons or tabs, each value in
any of those forms (``23.4,none,87.0``; ``S1: 23 cm; S2: none``). Each frame takes the
newest line that arrived since the last frame, or None (a missing reading, which the
model's policy handles). A line that does not parse, or holds another number of values
than there are sensors, is counted and kept for the view, never fatal.
"""

from __future__ import annotations

import contextlib
import math
import re
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from avoidctl.devices.health import Finding
from avoidctl.errors import InputError, Problem
from avoidctl.step.fusion import Fusion

_NUMBER = re.compile(
    r"^\s*(?:[A-Za-z][A-Za-z0-9_ ]*[:=]\s*)?([+-]?\d+(?:\.\d*)?|[+-]?\.\d+)\s*(?:cm)?\s*$",
    re.IGNORECASE,
)
_SEPARATORS = re.compile(r"[,;\t]")
_NO_ECHO = {"none", "no echo", "out of range", "-", "nan", "timeout"}
# USB VID:PID of Arduino UNOs and the common USB-serial chips of their clones.
ARDUINO_IDS = {
    (0x2341, 0x0043),
    (0x2341, 0x0001),
    (0x2341, 0x0243),
    (0x2A03, 0x0043),
    (0x1A86, 0x7523),
    (0x0403, 0x6001),
    (0x10C4, 0xEA60),
}
MAX_LINE = 200
FIRST_LINES = 5  # the start judges the sensor on this many lines after the first


class NoEcho:
    """The sensor heard no echo: nothing in range. Not a distance, and never 0 cm."""


NO_ECHO = NoEcho()


def parse_line(line: str) -> float | NoEcho | None:
    """A distance in cm, NO_ECHO, or None for a line that is not a reading.

    Never returns a negative, NaN or infinite distance.
    """
    text = line.strip()
    if not text or len(text) > MAX_LINE:
        return None
    if text.lower() in _NO_ECHO or text.lower().split(":")[-1].strip() in _NO_ECHO:
        return NO_ECHO
    match = _NUMBER.match(text)
    if match is None:
        return None
    value = float(match.group(1))
    if not math.isfinite(value) or value < 0:
        return None
    return value


def parse_values(line: str) -> tuple[float | NoEcho, ...] | None:
    """One value per sensor (as ``parse_line`` reads each), or None for a line that is
    not a reading: a single-value line gives one value."""
    if len(line) > MAX_LINE:
        return None
    parts = _SEPARATORS.split(line)
    values = tuple(value for part in parts if (value := parse_line(part)) is not None)
    return values if len(values) == len(parts) else None


def line_check(lines: Sequence[str], declared: int, port: str, seconds: float) -> Finding:
    """What the sensor's first lines say about it against the profile's ``declared``
    number of sensors: values a line as declared, another number (with the profile
    lines that fit what it sends), no reading at all, or nothing. The first line is left
    out when others came: opening the port may have cut it."""
    check = "sensor lines"
    if not lines:
        return Finding(
            check,
            False,
            f"the sensor on {port} sent nothing in {seconds:.1f} s",
            "is the sketch uploaded (firmware/hcsr04), the baud the sketch's Serial.begin "
            "(--sensor-baud), and is this the Arduino's port?",
        )
    judged = list(lines[1:] if len(lines) > 1 else lines)
    counts = Counter(len(v) for line in judged if (v := parse_values(line)) is not None)
    rate = f"{len(lines)} lines in {seconds:.1f} s"
    if not counts:
        return Finding(
            check,
            False,
            f"the sensor on {port} sent {rate}, none a reading (e.g. {judged[-1][:40]!r})",
            "check the baud (--sensor-baud, the sketch's Serial.begin) and that the sketch "
            "prints one reading a line",
        )
    sends, _ = counts.most_common(1)[0]
    if sends == declared:
        each = "value" if declared == 1 else "values"
        return Finding(check, True, f"{rate}, {declared} {each} a line, as the profile declares")
    example = next(line for line in judged if (v := parse_values(line)) and len(v) == sends)
    if sends == 1:
        fix = (
            f"remove the profile's sensors section, or upload firmware/hcsr04_multi with "
            f"SENSOR_COUNT = {declared}"
        )
    else:
        fix = f"add to the profile: sensors: {{count: {sends}}}"
    return Finding(
        check,
        False,
        f"the sensor on {port} sends {sends} value{'s' if sends > 1 else ''} a line "
        f"({example[:40]!r}), "
        f"the profile declares {declared}",
        fix,
    )


@dataclass(slots=True)
class LineStats:
    lines: int = 0
    readings: int = 0
    no_echo: int = 0
    bad: int = 0
    last_bad: str = ""
    reconnects: int = 0

    def as_json(self) -> dict[str, Any]:
        return {
            "lines": self.lines,
            "readings": self.readings,
            "no_echo": self.no_echo,
            "bad_lines": self.bad,
            "last_bad_line": self.last_bad,
            "reconnects": self.reconnects,
        }


class SensorLost(Exception):
    """The sensor's port went away and could not be reopened."""


@dataclass
class LineReader:
    """Splits a byte stream into lines and parses them; keeps the newest reading.

    ``sensors``: how many values a line holds; a line with another number is bad."""

    stats: LineStats = field(default_factory=LineStats)
    sensors: int = 1
    _buffer: bytes = b""

    def feed_all(self, data: bytes) -> list[float | NoEcho]:
        """Parse every complete line in ``data``: its readings and no-echoes, in order
        (of one sensor: with several, ``feed_lines``)."""
        return [line[0] for line in self.feed_lines(data)]

    def texts(self, data: bytes) -> list[str]:
        """The complete lines ``data`` ends (with what came before it), as text, empty
        ones left out; a line that never ends is garbage, taken as a line at MAX_LINE."""
        self._buffer += data
        *lines, self._buffer = self._buffer.split(b"\n")
        if len(self._buffer) > MAX_LINE:
            lines.append(self._buffer)
            self._buffer = b""
        decoded = (raw.decode("ascii", errors="replace").strip("\r\x00 ") for raw in lines)
        return [text for text in decoded if text]

    def feed_lines(self, data: bytes) -> list[tuple[float | NoEcho, ...]]:
        """Parse every complete line in ``data``: each line's values, one per sensor."""
        values: list[tuple[float | NoEcho, ...]] = []
        for text in self.texts(data):
            self.stats.lines += 1
            line = parse_values(text)
            if line is None or len(line) != self.sensors:
                self.stats.bad += 1
                self.stats.last_bad = text[:40]
                continue
            echoes = sum(isinstance(value, NoEcho) for value in line)
            self.stats.no_echo += echoes
            self.stats.readings += len(line) - echoes
            values.append(line)
        return values

    def feed(self, data: bytes) -> float | NoEcho | None:
        """Parse every complete line in ``data``; the newest reading or no-echo, or None."""
        values = self.feed_all(data)
        return values[-1] if values else None


class Sensor:
    """The Arduino on a serial port (a device path or any pyserial URL); with a ``fusion``
    of several sensors, a line holds a value per sensor, and ``read`` fuses them."""

    def __init__(self, port: str, baud: int = 115200, fusion: Fusion | None = None) -> None:
        self.port = port
        self.baud = baud
        self.fusion = fusion
        self.reader = LineReader(sensors=1 if fusion is None else fusion.count)
        self._each = self._no_readings()
        self._serial: Any = None
        self.serial_number: str | None = None
        self.first_heard = 0  # lines at first contact: none is a silent sensor

    def open(self) -> None:
        import serial

        try:
            self._serial = serial.serial_for_url(self.port, baudrate=self.baud, timeout=0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise InputError(
                Problem(f"cannot open the sensor port: {exc}", field="--sensor", source=self.port)
            ) from None

    def _bytes(self) -> bytes:
        import serial

        try:
            # in_waiting counts only what the kernel has moved into the port's queue, which
            # lags on a busy machine: reading a byte then left whole lines unread, and the
            # frame without a reading. The port does not block (timeout 0), so ask for all.
            data: bytes = self._serial.read(max(self._serial.in_waiting, 4096))
        except (serial.SerialException, OSError) as exc:
            raise SensorLost(str(exc)) from None
        return data

    def read(self) -> float | None:
        """The newest reading since the last call (no echo counts as missing), or None;
        with several sensors, the newest line's readings fused (each kept for the log).

        Raises SensorLost when the port fails; the caller decides to ``try_reopen``."""
        if self.fusion is not None:
            each = self.read_each()
            self._each = np.array([[math.nan if v is None else v for v in each]])
            return self.fusion.fuse_frame(each)
        data = self._bytes()
        value = self.reader.feed(data) if data else None
        return value if isinstance(value, float) else None

    def read_each(self) -> tuple[float | None, ...]:
        """Each sensor's value in the newest line since the last call (no echo counts as
        missing, None), all None when no line came. Raises SensorLost as ``read`` does."""
        data = self._bytes()
        lines = self.reader.feed_lines(data) if data else []
        newest = lines[-1] if lines else (NO_ECHO,) * self.reader.sensors
        return tuple(value if isinstance(value, float) else None for value in newest)

    def take_each(self) -> np.ndarray | None:
        """Each sensor's raw reading at the last ``read`` (1 x sensors, NaN missing), for the
        frame log, then none until the next read (a frame the sensor was lost); None with
        one sensor."""
        each, self._each = self._each, self._no_readings()
        return each

    def _no_readings(self) -> np.ndarray | None:
        return None if self.fusion is None else np.full((1, self.fusion.count), math.nan)

    def first_contact(self, wait_s: float) -> Finding:
        """The first lines the sensor sends (up to ``wait_s``; an Arduino restarts when
        its port opens), checked by ``line_check``; they are not readings of the run."""
        started = time.monotonic()
        lines: list[str] = []
        while len(lines) <= FIRST_LINES and time.monotonic() - started < wait_s:
            data = self._bytes()
            if not data:
                time.sleep(0.02)
                continue
            lines += self.reader.texts(data)  # split, not counted: no reading of the run
        self.reader = LineReader(self.reader.stats, self.reader.sensors)
        self.first_heard = len(lines)
        return line_check(lines, self.reader.sensors, self.port, time.monotonic() - started)

    def silence(self) -> str:
        """Why no reading comes, as far as the port tells (when no line came at all: a
        line that came and did not parse the caller names from the stats)."""
        return f"no line on {self.port}"

    def lines(self) -> list[float | NoEcho]:
        """Every reading and no-echo that arrived since the last call (calibration)."""
        data = self._bytes()
        return self.reader.feed_all(data) if data else []

    def drain(self) -> None:
        """Forget what arrived so far (readings taken before the object was in place)."""
        while self._bytes():
            pass
        self.reader = LineReader(self.reader.stats, self.reader.sensors)

    def try_reopen(self) -> bool:
        """One attempt to reopen the port (the loop calls it once a frame while lost)."""
        import serial

        self.close()
        try:
            self._serial = serial.serial_for_url(self.port, baudrate=self.baud, timeout=0)
        except (serial.SerialException, OSError, ValueError):
            return False
        self.reader = LineReader(self.reader.stats, self.reader.sensors)
        self.reader.stats.reconnects += 1
        return True

    def close(self) -> None:
        if self._serial is not None:
            with contextlib.suppress(Exception):
                self._serial.close()
            self._serial = None


def detect_port() -> tuple[str, str | None]:
    """The one Arduino-like USB serial port (device, serial number), or a clear error."""
    from serial.tools import list_ports

    found = [p for p in list_ports.comports() if (p.vid, p.pid) in ARDUINO_IDS]
    if len(found) == 1:
        return found[0].device, found[0].serial_number
    if not found:
        raise InputError(
            Problem(
                "no Arduino found on USB; plug it in, or give --sensor PORT "
                "(a device such as /dev/ttyACM0, or a pyserial URL), or try --sim",
                field="--sensor",
            )
        )
    names = ", ".join(p.device for p in found)
    raise InputError(
        Problem(f"several Arduinos found ({names}); choose one with --sensor", field="--sensor")
    )
