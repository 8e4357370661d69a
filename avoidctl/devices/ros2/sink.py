"""``avoidctl run --ros2``: each frame published on ROS 2 topics once it is in the log,
the names, types and values an MCAP export of the log has (avoidctl.records.ros2_topics
maps a frame to its messages for both), in the layouts of the run's ROS 2 release, as
the node's own topics (avoidctl.records.ros2_names). Stamps are the frame's measured
start on the wall clock. A frame without a reading publishes no Range: a held distance
is no measurement, and never goes out with a fresh stamp.

Besides the frames, what a robot node publishes: the arm's measured angles on
``joint_states`` (stamped when they were asked for), the sensor's place on
``tf_static`` (once, latched), each sensor's reading of several on ``~/range/NAME``, the
run's events on ``~/events`` (std_msgs/String, one JSON object each) and its health on
``diagnostics`` (diagnostic_msgs/DiagnosticArray, once a second).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from avoidctl.devices.ros2.dds import Publisher, require_cyclonedds
from avoidctl.records import ros2_names as names
from avoidctl.records.ros2_topics import (
    JOINT_NAMES,
    SENSOR_FRAME_ID,
    Distro,
    Event,
    FrameValues,
    messages,
    sensor_topic,
)
from avoidctl.step.envelope import Command
from avoidctl.step.model import Frame

if TYPE_CHECKING:
    from avoidctl.config.profile import SensorMount
    from avoidctl.devices.ros2 import messages as msg

OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus levels


def unix_offset_s() -> float:
    """The wall clock minus the monotonic clock, now: a monotonic time plus this is the
    same moment on the wall clock (what ROS 2 stamps are)."""
    return time.time() - time.monotonic()


@dataclass(frozen=True, slots=True)
class Diagnosis:
    """One part's health, as a diagnostic_msgs/DiagnosticStatus says it."""

    part: str  # loop, sensor, arm
    level: int  # OK, WARN, ERROR
    message: str
    hardware_id: str = ""
    values: dict[str, str] = field(default_factory=dict)


class Ros2FrameSink:
    """A publisher per topic, on one domain, in ``distro``'s layouts, named as ``node``'s;
    ``sensors``: the names of several sensors, each with its own Range topic."""

    def __init__(
        self,
        domain: int,
        node: names.NodeName,
        clamp_cm: tuple[float, float],
        distro: Distro,
        mount: SensorMount,
        sensors: Sequence[str] = (),
    ) -> None:
        require_cyclonedds()
        from avoidctl.devices.ros2 import messages as msg

        self.node = node
        self.clamp_cm = clamp_cm
        self.distro = distro
        self.offset_s = unix_offset_s()
        self._types = msg.ros_types(distro)
        self.sensors = tuple(sensors)
        topics = [*distro.topics, *(sensor_topic(distro, s) for s in self.sensors)]
        self._publishers: dict[str, Publisher[Any]] = {
            topic.name: Publisher(domain, node.own(topic.name), self._types[topic.type])
            for topic in topics
        }
        self._joints = Publisher(domain, node.resolve(names.JOINT_STATES, ""), msg.JointState)
        self._events = Publisher(domain, node.resolve(names.EVENTS, ""), msg.String)
        self._health = Publisher(domain, node.resolve(names.DIAGNOSTICS, ""), msg.DiagnosticArray)
        # kept for the run: a latched message lasts as long as its writer
        self._tf = Publisher(domain, node.resolve(names.TF_STATIC, ""), msg.TFMessage, latched=True)
        self._tf.write(msg.TFMessage([sensor_transform(mount, self._stamp(time.monotonic()))]))
        self.topics = [p.name for p in self._publishers.values()]
        self.topics += [p.name for p in (self._joints, self._tf, self._events, self._health)]

    def _stamp(self, monotonic_s: float) -> msg.Time:
        from avoidctl.devices.ros2.messages import Time

        sec, nanosec = divmod(round((monotonic_s + self.offset_s) * 1e9), 1_000_000_000)
        return Time(sec, nanosec)

    def publish(
        self,
        started_at: float,
        frame: Frame,
        command: Command,
        each_cm: Sequence[float] = (),
        measured: tuple[float, Sequence[float]] | None = None,
    ) -> None:
        """The frame that started at ``started_at`` (monotonic seconds), and the targets
        sent to the arm for it; each sensor's reading (NaN: none, and nothing is
        published); the arm's angles (degrees) asked for at a monotonic time, if new."""
        from avoidctl.devices.ros2.messages import Header, JointState, from_dict

        values = FrameValues(
            round((started_at + self.offset_s) * 1e9),
            frame.distance_cm,
            frame.s,
            frame.n,
            frame.phase.value,
            tuple(command.target),
            measured=frame.distance_raw_cm is not None,
            each=tuple(
                (name, None if math.isnan(cm) else cm)
                for name, cm in zip(self.sensors, each_cm, strict=False)
            ),
        )
        framed = messages(values, self.clamp_cm, self.distro)
        for topic, fields in framed.items():
            self._publishers[topic.name].write(from_dict(self._types[topic.type], fields))
        if measured is not None:
            asked_at, degrees = measured
            self._joints.write(
                JointState(
                    header=Header(stamp=self._stamp(asked_at)),
                    name=list(JOINT_NAMES),
                    position=[math.radians(a) for a in degrees],
                )
            )

    def publish_events(self, events: list[Event]) -> None:
        """One std_msgs/String an event, as an export's MCAP has it (``Event.message``)."""
        from avoidctl.devices.ros2.messages import String

        for event in events:
            self._events.write(String(**event.message()))

    def diagnose(self, now: float, parts: list[Diagnosis]) -> None:
        """The run's health at ``now`` (monotonic seconds); each part is named ``NODE:
        PART``, as diagnostic_updater names a node's."""
        from avoidctl.devices.ros2 import messages as msg

        statuses = [
            msg.DiagnosticStatus(
                level=d.level,
                name=f"{self.node.name}: {d.part}",
                message=d.message,
                hardware_id=d.hardware_id,
                values=[msg.KeyValue(k, v) for k, v in d.values.items()],
            )
            for d in parts
        ]
        self._health.write(msg.DiagnosticArray(msg.Header(stamp=self._stamp(now)), statuses))


def sensor_transform(mount: SensorMount, stamp: msg.Time) -> msg.TransformStamped:
    """``avoidctl_sensor`` in the arm's base frame, from the profile's ``sensor_mount``
    (roll, pitch, yaw about the fixed x, y, z axes, as ROS's RPY)."""
    from avoidctl.devices.ros2 import messages as msg

    r, p, y = (math.radians(a) / 2 for a in mount.rpy_deg)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    rotation = msg.Quaternion(
        x=sr * cp * cy - cr * sp * sy,
        y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy,
        w=cr * cp * cy + sr * sp * sy,
    )
    return msg.TransformStamped(
        header=msg.Header(stamp=stamp, frame_id=names.BASE_FRAME),
        child_frame_id=SENSOR_FRAME_ID,
        transform=msg.Transform(msg.Vector3(*mount.xyz_m), rotation),
    )
