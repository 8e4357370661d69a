"""``run --audience ros2:/TOPIC``: how many people watch, from a person tracker, read once
a frame: the newest count since the frame before, or the one before that when none came,
so a tracker that publishes only on a change works. The live view's digit keys set it
too; the last word wins, and every frame logs it.

A ROS4HRI topic (one with a ``humans`` part: /humans/persons/tracked, remapped or not)
is an hri_msgs/IdsList, the ids of the people tracked now: its length is the audience.
Any other topic is a std_msgs/UInt8 count. Either is read from volatile publishers and
from latched (transient-local) ones, whose last word, published before the run began,
is the audience from the first frame."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from avoidctl.devices.ros2.dds import Subscription, require_cyclonedds, topic_name
from avoidctl.devices.ros2.source import SCHEME
from avoidctl.step.names import MAX_AUDIENCE

if TYPE_CHECKING:
    from avoidctl.devices.ros2.messages import IdsList, UInt8

ROS4HRI_PART = "humans"  # ROS4HRI's topics are under /humans/ (its REP 155)


def is_ros4hri(topic: str) -> bool:
    return ROS4HRI_PART in topic.split("/")


class Ros2Audience:
    def __init__(self, given: str, domain: int) -> None:
        self.topic = topic_name(given.removeprefix(SCHEME), "--audience")
        self.domain = domain
        ros4hri = is_ros4hri(self.topic)
        self.kind = "hri_msgs/IdsList: the people it lists" if ros4hri else "std_msgs/UInt8"
        self._subscription: Subscription[Any] | None = None
        self._count: Callable[[Any], int] = len

    def open(self) -> None:
        require_cyclonedds()
        from avoidctl.devices.ros2.messages import IdsList, UInt8

        if is_ros4hri(self.topic):
            kind: type[IdsList | UInt8] = IdsList
            self._count = lambda message: len(message.ids)
        else:
            kind, self._count = UInt8, lambda message: int(message.data)
        self._subscription = Subscription(self.domain, self.topic, kind, latched=True)

    def latest(self, current: int) -> int:
        """The newest count that arrived since the last call, else ``current``."""
        assert self._subscription is not None, "open() first"
        messages = self._subscription.take()
        return min(self._count(messages[-1]), MAX_AUDIENCE) if messages else current
