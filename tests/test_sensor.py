"""The sensor line protocol: the sketch's lines and the common third-party formats."""

from __future__ import annotations

import math
import time

import pytest
import serial
from hypothesis import given
from hypothesis import strategies as st

from avoidctl.devices.sensor import NO_ECHO, LineReader, Sensor, parse_line
from avoidctl.devices.virtual.arduino import VirtualArduino


@pytest.mark.parametrize(
    ("line", "value"),
    [
        ("23.4", 23.4),
        ("23", 23.0),
        ("23 cm", 23.0),
        ("23.4cm", 23.4),
        ("Distance: 23.4 cm", 23.4),
        ("distance=23.4", 23.4),
        ("Ping: 23cm", 23.0),
        ("  17.0\r", 17.0),
        ("3300.5", 3300.5),
        ("0", 0.0),
    ],
)
def test_accepted_formats(line: str, value: float) -> None:
    assert parse_line(line) == value


@pytest.mark.parametrize(
    "line", ["none", "NONE", "Distance: none", "out of range", "Ping: timeout"]
)
def test_no_echo_is_not_a_distance(line: str) -> None:
    assert parse_line(line) is NO_ECHO


@pytest.mark.parametrize(
    "line", ["", "hello", "-5", "12.3.4", "inf", "1e999", "23 mm", "Distance 23"]
)
def test_rejected_lines(line: str) -> None:
    assert parse_line(line) is None


@given(st.binary(max_size=400), st.lists(st.integers(min_value=0, max_value=400), max_size=8))
def test_reader_never_raises_and_yields_only_sane_distances(data: bytes, cuts: list[int]) -> None:
    reader = LineReader()
    points = sorted({min(c, len(data)) for c in cuts})
    for chunk in (data[a:b] for a, b in zip([0, *points], [*points, len(data)], strict=True)):
        value = reader.feed(chunk)
        if isinstance(value, float):
            assert math.isfinite(value) and value >= 0
    stats = reader.stats
    assert stats.lines == stats.readings + stats.no_echo + stats.bad


def test_reader_counts_bad_lines_and_keeps_the_newest() -> None:
    reader = LineReader()
    assert reader.feed(b"12.0\r\ngarbage\r\n30.5\r\n4") == 30.5
    assert reader.stats.bad == 1 and reader.stats.last_bad == "garbage"
    assert reader.feed(b"0.5\n") == 40.5


def test_sensor_reads_the_virtual_arduino_over_a_pty() -> None:
    with VirtualArduino([42.0], line_format="Distance: {:.1f} cm") as device:
        sensor = Sensor(device.path)
        sensor.open()
        deadline = time.monotonic() + 2
        value = None
        while value is None and time.monotonic() < deadline:
            time.sleep(0.07)
            value = sensor.read()
        assert value == 42.0
        # a poll byte gets an answer at once, even with streaming stopped
        port = serial.Serial(device.path, 115200, timeout=0.5)
        port.write(b"s")
        time.sleep(0.2)
        port.reset_input_buffer()
        port.write(b"p")
        assert port.readline() == b"Distance: 42.0 cm\r\n"
        port.close()
        sensor.close()


def _port(device: str, vid: int | None, pid: int | None, serial_number: str | None = None):  # type: ignore[no-untyped-def]
    from serial.tools.list_ports_common import ListPortInfo

    info = ListPortInfo(device, skip_link_detection=True)
    info.vid, info.pid, info.serial_number = vid, pid, serial_number
    return info


def test_detect_port_picks_the_one_arduino(monkeypatch: pytest.MonkeyPatch) -> None:
    from serial.tools import list_ports

    from avoidctl.devices.sensor import detect_port
    from avoidctl.errors import InputError

    ports = [_port("/dev/ttyS0", None, None), _port("/dev/ttyACM0", 0x2341, 0x0043, "8573")]
    monkeypatch.setattr(list_ports, "comports", lambda: ports)
    assert detect_port() == ("/dev/ttyACM0", "8573")
    ports.append(_port("/dev/ttyUSB0", 0x1A86, 0x7523))
    with pytest.raises(InputError, match="several Arduinos found"):
        detect_port()
    ports[:] = [_port("/dev/ttyS0", None, None)]
    with pytest.raises(InputError, match="no Arduino found"):
        detect_port()


class LaggingPort:
    """A port whose in_waiting does not count yet what a read returns, as a busy machine's
    tty does while the kernel has not moved received bytes into the port's queue (that
    lag cannot be made to happen on demand with a real pty, so this stands in for it)."""

    in_waiting = 0

    def __init__(self, data: bytes) -> None:
        self.data = data

    def read(self, size: int) -> bytes:
        out, self.data = self.data[:size], self.data[size:]
        return out


def test_lines_not_yet_counted_by_in_waiting_are_read_whole() -> None:
    sensor = Sensor("lagging")
    sensor._serial = LaggingPort(b"10.0\r\n" * 10)  # type: ignore[assignment]
    assert sensor.read() == 10.0 and sensor.reader.stats.readings == 10
