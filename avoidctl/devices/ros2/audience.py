"""``run --audience ros2:/TOPIC``: how many people watch, from a std_msgs/UInt8 topic (a
person tracker's count), read once a frame: the newest count since the frame before, or
the one before that when none came, so a tracker that publishes only on a change works.
The live view's digit keys set it too; the last word wins, and every frame logs it."""

from __future__ import annotations

from typing import TYPE_CHECKING

from avoidctl.devices.ros2.dds import Subscription, require_cyclonedds, topic_name
from avoidctl.devices.ros2.source import SCHEME

if TYPE_CHECKING:
    from avoidctl.devices.ros2.messages import UInt8


class Ros2Audience:
    def __init__(self, given: str, domain: int) -> None:
        self.topic = topic_name(given.removeprefix(SCHEME), "--audience")
        self.domain = domain
        self._subscription: Subscription[UInt8] | None = None

    def open(self) -> None:
        require_cyclonedds()
        from avoidctl.devices.ros2.messages import UInt8

        self._subscription = Subscription(self.domain, self.topic, UInt8)

    def latest(self, current: int) -> int:
        """The newest count that arrived since the last call, else ``current``."""
        assert self._subscription is not None, "open() first"
        counts = self._subscription.take()
        return int(counts[-1].data) if counts else current
