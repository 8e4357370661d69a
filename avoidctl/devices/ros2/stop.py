"""The node's stop input: a std_msgs/Empty on ``~/stop`` (``--ros2-stop`` names another)
ends the run as SIGTERM does, the arm back to neutral, but as asked for: exit 0, end
reason ``ros2-stop``. Read reliably, as a command must be (``ros2 topic pub --once``
publishes reliably)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from avoidctl.devices.ros2.dds import Subscription

if TYPE_CHECKING:
    from avoidctl.devices.ros2.messages import Empty

END_REASON = "ros2-stop"


class Ros2Stop:
    def __init__(self, domain: int, topic: str) -> None:
        from avoidctl.devices.ros2.messages import Empty

        self.topic = topic
        self._subscription: Subscription[Empty] = Subscription(domain, topic, Empty, reliable=True)

    def asked(self) -> bool:
        """A stop message arrived since the last call."""
        return bool(self._subscription.take())
