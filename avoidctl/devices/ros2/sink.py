"""``avoidctl run --ros2``: each frame published on ROS 2 topics once it is in the log,
the names, types and values an MCAP export of the log has (avoidctl.records.ros2_topics
maps a frame to its messages for both), in the layouts of the run's ROS 2 release. Stamps
are the frame's measured start on the wall clock. A frame without a reading publishes no
Range: a held distance is no measurement, and never goes out with a fresh stamp."""

from __future__ import annotations

import time
from typing import Any

from avoidctl.devices.ros2.dds import Publisher, require_cyclonedds
from avoidctl.records.ros2_topics import Distro, FrameValues, messages
from avoidctl.step.envelope import Command
from avoidctl.step.model import Frame


def unix_offset_s() -> float:
    """The wall clock minus the monotonic clock, now: a monotonic time plus this is the
    same moment on the wall clock (what ROS 2 stamps are)."""
    return time.time() - time.monotonic()


class Ros2FrameSink:
    """A publisher per topic, on one domain, in ``distro``'s layouts."""

    def __init__(self, domain: int, clamp_cm: tuple[float, float], distro: Distro) -> None:
        require_cyclonedds()
        from avoidctl.devices.ros2.messages import ros_types

        self.clamp_cm = clamp_cm
        self.distro = distro
        self.offset_s = unix_offset_s()
        self._types = ros_types(distro)
        self._publishers: dict[str, Publisher[Any]] = {
            topic.name: Publisher(domain, topic.name, self._types[topic.type])
            for topic in distro.topics
        }

    def publish(self, started_at: float, frame: Frame, command: Command) -> None:
        """The frame that started at ``started_at`` (monotonic seconds), and the targets
        sent to the arm for it."""
        from avoidctl.devices.ros2.messages import from_dict

        values = FrameValues(
            round((started_at + self.offset_s) * 1e9),
            frame.distance_cm,
            frame.s,
            frame.n,
            frame.phase.value,
            tuple(command.target),
            measured=frame.distance_raw_cm is not None,
        )
        for topic, fields in messages(values, self.clamp_cm, self.distro).items():
            self._publishers[topic.name].write(from_dict(self._types[topic.type], fields))
