"""``--sensor ros2:/TOPIC``: distances from a sensor_msgs/Range topic, read once a frame
with the interface of the serial Sensor, so the live loop runs the same with either.

Each frame takes the newest Range that arrived since the frame before, or none; a
reading is handed to one frame only, as the serial sensor's are. A frame without one is
a missing reading, which the profile's ``missing_reading`` policy holds for ``hold_s``
and then reads as nobody there: a reading older than ``hold_s`` counts as missing, the
frame log records the frames that really had one, and the run replays exactly.

Range.msg and REP 117: ``+Inf`` is nobody there (a reading of the clamp's
``above_max_cm``), ``-Inf`` a detection too close to measure (a hand touching: 0 cm, below
any near limit); a finite ``range`` outside [min_range, max_range] and NaN are to be
discarded, missing readings counted like the serial sensor's no-echo. A message stamped
more than ``--ros2-max-age`` from now is stale (a reading that old, or from a clock that
far off, must not drive the arm): missing, counted, and said once. An unstamped message
(a zero stamp) is taken as it comes. The Range read is in the layout of the run's ROS 2
release (``--ros2-distro``): a publisher of another release is not read at all.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from avoidctl.config.profile import Clamp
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


DEFAULT_MAX_AGE_S = 0.3  # three frames: a reading older than that is not the hand now
TOUCHING_CM = 0.0  # -Inf: closer than the sensor measures, below any clamp's near limit


def parse_range(message: AnyRange, nobody_cm: float) -> float | NoEcho | None:
    """The distance in cm (``nobody_cm`` for +Inf, TOUCHING_CM for -Inf), NO_ECHO for a
    range to be discarded, or None for a message that is no reading: limits that are not
    0 <= min_range <= max_range, or equal (a fixed-distance ranger's) with a finite range
    (a range of -1 m inside limits of -10..4 m is no hand touching)."""
    low, high, value = message.min_range, message.max_range, message.range
    if not (math.isfinite(low) and math.isfinite(high) and 0 <= low <= high):
        return None
    if math.isinf(value):
        return nobody_cm if value > 0 else TOUCHING_CM
    if low == high:
        return None
    if not low <= value <= high:  # NaN too
        return NO_ECHO
    return value * 100


def stamp_s(message: AnyRange) -> float | None:
    """The header's stamp in Unix seconds, None when unstamped (zero)."""
    stamp = message.header.stamp
    return stamp.sec + stamp.nanosec * 1e-9 if stamp.sec or stamp.nanosec else None


@dataclass
class RangeStats(LineStats):
    """The serial sensor's counts, and the messages refused as stale."""

    stale: int = 0
    last_stale_age_s: float | None = None  # now minus its stamp (negative: from ahead)

    def as_json(self) -> dict[str, Any]:
        return {**super().as_json(), "stale": self.stale, "last_stale_age_s": self.last_stale_age_s}


@dataclass
class RangeReader:
    """Range messages in, readings out, counted as the serial sensor's lines are (a
    message is a line; the live view and the sidecar show the same counts). ``nobody_cm``:
    what +Inf reads as; ``max_age_s``: how far a stamp may be from now."""

    stats: RangeStats = field(default_factory=RangeStats)
    nobody_cm: float = Clamp().above_max_cm
    max_age_s: float = DEFAULT_MAX_AGE_S
    newest_stale: bool = False  # the newest message fed was stale

    def feed(self, messages: list[AnyRange], now_s: float | None = None) -> float | NoEcho | None:
        """The newest message's reading, or None when none came; NO_ECHO when it is
        stale. ``now_s``: the wall clock (Unix seconds), taken when not given."""
        value: float | NoEcho | None = None
        for message in messages:
            self.stats.lines += 1
            self.newest_stale = False
            value = parse_range(message, self.nobody_cm)
            if value is None:
                self.stats.bad += 1
                self.stats.last_bad = f"Range limits {message.min_range:g}..{message.max_range:g} m"
            elif (age := self._age(message, now_s)) is not None:
                value, self.newest_stale = NO_ECHO, True
                self.stats.stale += 1
                self.stats.last_stale_age_s = round(age, 3)
            elif isinstance(value, NoEcho):
                self.stats.no_echo += 1
            else:
                self.stats.readings += 1
        return value

    def _age(self, message: AnyRange, now_s: float | None) -> float | None:
        """How old the message's stamp is, when it is further from now than max_age_s."""
        stamped = stamp_s(message)
        if stamped is None:
            return None
        age = (time.time() if now_s is None else now_s) - stamped
        return age if abs(age) > self.max_age_s else None


class Ros2Range:
    """A sensor_msgs/Range topic on a ROS 2 domain, in ``distro``'s layout, as the run's
    sensor; ``say`` tells the user, once, that its messages are stale."""

    def __init__(
        self,
        sensor: str,
        domain: int,
        distro: Distro,
        reader: RangeReader | None = None,
        say: Callable[[str], None] | None = None,
    ) -> None:
        self.topic = topic_name(sensor.removeprefix(SCHEME), "--sensor")
        self.port = SCHEME + self.topic
        self.domain = domain
        self.distro = distro
        self.serial_number: str | None = None
        self.reader = reader or RangeReader()
        self._say = say
        self._stale_said = False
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
        stats = self.reader.stats
        value = self.reader.feed(self._subscription.take())
        if self.reader.newest_stale and not self._stale_said and self._say is not None:
            self._stale_said = True
            self._say(
                f"Range messages on {self.topic} are stamped {stats.last_stale_age_s:g} s "
                f"from now, more than --ros2-max-age {self.reader.max_age_s:g} s: not used "
                "(each counted as stale in the sidecar); check the publisher's clock, or "
                "raise --ros2-max-age"
            )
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
        """What the domain shows of the topic's publishers: one whose messages are stale,
        none, one of another type or layout (naming both), or one that sends nothing."""
        assert self._subscription is not None, "open() first"
        matched, others = self._subscription.publishers()
        if self.reader.newest_stale:
            age, most = self.reader.stats.last_stale_age_s, self.reader.max_age_s
            return (
                f"its messages are stamped {age:g} s from now, more than --ros2-max-age {most:g} s"
            )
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
