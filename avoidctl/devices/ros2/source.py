"""``--sensor ros2:/TOPIC``: distances from a sensor_msgs/Range topic, read once a frame
with the interface of the serial Sensor, so the live loop runs the same with either.

Each frame takes the newest Range that arrived since the frame before, or none; a
reading is handed to one frame only, as the serial sensor's are. A frame without one is
a missing reading, which the profile's ``missing_reading`` policy holds for ``hold_s``
and then reads as nobody there: a reading older than ``hold_s`` counts as missing, the
frame log records the frames that really had one, and the run replays exactly.
A ``range`` outside [min_range, max_range], NaN or infinite (REP 117's "nothing in
range") is a missing reading too, counted like the serial sensor's no-echo. The Range
read is in the layout of the run's ROS 2 release (``--ros2-distro``): a publisher of
another release is not read at all.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from avoidctl.devices.health import Finding
from avoidctl.devices.ros2.dds import Subscription, require_cyclonedds, topic_name
from avoidctl.devices.sensor import NO_ECHO, LineStats, NoEcho

if TYPE_CHECKING:
    from avoidctl.devices.ros2.messages import AnyRange
    from avoidctl.records.ros2_topics import Distro

SCHEME = "ros2:"


def is_ros2(sensor: str | None) -> bool:
    """``--sensor`` names a ROS 2 topic rather than a serial port."""
    return sensor is not None and sensor.startswith(SCHEME)


def parse_range(message: AnyRange) -> float | NoEcho | None:
    """The distance in cm, NO_ECHO when the message says nothing is in range, or None
    for a message that is no reading: limits that are not 0 <= min_range < max_range
    (a range of -1 m inside limits of -10..4 m is no hand touching)."""
    low, high = message.min_range, message.max_range
    if not (math.isfinite(low) and math.isfinite(high) and 0 <= low < high):
        return None
    value = message.range
    if not math.isfinite(value) or not message.min_range <= value <= message.max_range:
        return NO_ECHO
    return value * 100


@dataclass
class RangeReader:
    """Range messages in, readings out, counted as the serial sensor's lines are (a
    message is a line; the live view and the sidecar show the same counts)."""

    stats: LineStats = field(default_factory=LineStats)

    def feed(self, messages: list[AnyRange]) -> float | NoEcho | None:
        """The newest message's reading, or None when none came."""
        value: float | NoEcho | None = None
        for message in messages:
            self.stats.lines += 1
            value = parse_range(message)
            if value is None:
                self.stats.bad += 1
                self.stats.last_bad = f"Range limits {message.min_range:g}..{message.max_range:g} m"
            elif isinstance(value, NoEcho):
                self.stats.no_echo += 1
            else:
                self.stats.readings += 1
        return value


class Ros2Range:
    """A sensor_msgs/Range topic on a ROS 2 domain, in ``distro``'s layout, as the run's
    sensor."""

    def __init__(self, sensor: str, domain: int, distro: Distro) -> None:
        self.topic = topic_name(sensor.removeprefix(SCHEME), "--sensor")
        self.port = SCHEME + self.topic
        self.domain = domain
        self.distro = distro
        self.serial_number: str | None = None
        self.reader = RangeReader()
        self.first_heard = 0  # messages at first contact: none is a silent topic
        self._subscription: Subscription[AnyRange] | None = None

    def open(self) -> None:
        require_cyclonedds()
        from avoidctl.devices.ros2.messages import range_type

        self._subscription = Subscription(self.domain, self.topic, range_type(self.distro))

    def read(self) -> float | None:
        """The newest reading since the last call, in cm, or None (none came, or it was
        out of range)."""
        assert self._subscription is not None, "open() first"
        value = self.reader.feed(self._subscription.take())
        return value if isinstance(value, float) else None

    def first_contact(self, wait_s: float) -> Finding:
        """The first Range message, waited for up to ``wait_s`` (it is not a reading of
        the run); when none comes, what the domain shows instead (``silence``)."""
        assert self._subscription is not None, "open() first"
        started = time.monotonic()
        while time.monotonic() - started < wait_s:
            if messages := self._subscription.take():
                self.first_heard = len(messages)
                return Finding("sensor topic", True, f"Range messages on {self.topic}")
            time.sleep(0.02)
        return Finding(
            "sensor topic",
            False,
            f"no Range message on {self.topic} in {wait_s:g} s: {self.silence()}",
            "start the sensor's node, or give the topic it publishes (ros2 topic list), "
            "and the same ROS_DOMAIN_ID",
        )

    def silence(self) -> str:
        """What the domain shows of the topic's publishers: none, one of another type
        or layout (naming both), or one that sends nothing."""
        assert self._subscription is not None, "open() first"
        matched, others = self._subscription.publishers()
        if matched:
            return f"{matched} publisher(s) of it, silent"
        wanted = f"{self.distro.name}'s sensor_msgs/Range"
        if not others:
            return f"no publisher on {self.topic}"
        kind = others[0].replace("::msg::dds_::", "/").rstrip("_")
        if kind == "sensor_msgs/Range":
            return (
                f"a publisher of sensor_msgs/Range in another layout than {wanted} (another "
                "ROS 2 release's: --ros2-distro)"
            )
        return f"a publisher of {kind} on {self.topic}, not of {wanted}"

    def try_reopen(self) -> bool:
        """A topic is never lost (a publisher that stops is missing readings)."""
        return True

    def close(self) -> None:
        self._subscription = None
