"""The Foxglove channels of a frame: what ``run --foxglove`` serves live and what ``export
--format mcap --schemas foxglove`` writes, in Foxglove's own schemas and no ROS message
definitions, from one mapping, so the app shows a run and its recording alike.

The numbers (the range, s with e_th and e_max, n, the phase) are JSON with a JSON schema,
so the Plot and State Transitions panels read each field by name; the arm is
``foxglove.JointStates`` (the targets, by the URDF's joint names) and
``foxglove.FrameTransforms`` (its links posed at them, which the 3D panel draws); the
events are ``foxglove.Log`` lines for the Log panel. The SDK (``foxglove-sdk``, the
``foxglove`` extra) is imported only by ``FoxgloveChannels``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import orjson

from avoidctl.records.ros2_topics import JOINT_NAMES

if TYPE_CHECKING:
    import foxglove

RANGE = "/avoidctl/range"  # the filtered distance; a profile's sensors: /avoidctl/range/K raw
DISLIKE = "/avoidctl/dislike"
MOMENTARY = "/avoidctl/momentary"
PHASE = "/avoidctl/phase"
JOINT_TARGETS = "/avoidctl/joint_targets"
TRANSFORMS = "/tf"
EVENTS = "/avoidctl/events"
BASE_FRAME = "joint1"  # the arm's base link in the URDF

_TIME = {
    "type": "object",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
}
_NUMBER = {"type": "number"}
_MAYBE = {"type": ["number", "null"]}  # a missing reading
_TEXT = {"type": "string"}


def _schema(title: str, fields: dict[str, Any]) -> dict[str, Any]:
    return {
        "title": title,
        "type": "object",
        "properties": {"timestamp": _TIME, "frame": {"type": "integer"}, **fields},
    }


# schema name -> its JSON schema
JSON_SCHEMAS: dict[str, dict[str, Any]] = {
    "avoidctl.Range": _schema(
        "A distance in metres (null: no reading) and the clamp it is read within",
        {"range_m": _MAYBE, "distance_cm": _MAYBE, "min_range_m": _NUMBER, "max_range_m": _NUMBER},
    ),
    "avoidctl.Dislike": _schema(
        "s, the accumulated dislike, and its thresholds: e_th (tolerance), e_th_eff (as "
        "lowered by the long-term strain) and e_max; null: not known",
        {"s": _NUMBER, "e_th": _MAYBE, "e_th_eff": _MAYBE, "e_max": _MAYBE},
    ),
    "avoidctl.Momentary": _schema("n, the momentary dislike", {"n": _NUMBER}),
    "avoidctl.Phase": _schema(
        "What the robot shows and feels",
        {
            "phase": _TEXT,
            "felt_phase": _TEXT,
            "motion": _TEXT,
            "intensity": _NUMBER,
            "event": _TEXT,
        },
    ),
}

# The myCobot 280 Pi's joints (elephantrobotics' mycobot_description, mycobot_280_pi.urdf):
# name, parent link, child link, origin xyz (m) and rpy (rad); every axis is z.
ARM_CHAIN = (
    (JOINT_NAMES[0], "joint1", "joint2", (0.0, 0.0, 0.13956), (0.0, 0.0, 0.0)),
    (JOINT_NAMES[1], "joint2", "joint3", (0.0, 0.0, -0.001), (0.0, 1.5708, -1.5708)),
    (JOINT_NAMES[2], "joint3", "joint4", (-0.1104, 0.0, 0.0), (0.0, 0.0, 0.0)),
    (JOINT_NAMES[3], "joint4", "joint5", (-0.096, 0.0, 0.06462), (0.0, 0.0, -1.5708)),
    (JOINT_NAMES[4], "joint5", "joint6", (0.0, -0.07318, -0.001), (1.5708, -1.5708, 0.0)),
    (JOINT_NAMES[5], "joint6", "joint6_flange", (0.0, 0.0456, 0.0), (-1.5708, 0.0, 0.0)),
)

Quaternion = tuple[float, float, float, float]  # x, y, z, w


def _rpy(roll: float, pitch: float, yaw: float) -> Quaternion:
    """URDF's fixed-axis roll, pitch, yaw (Rz(yaw) Ry(pitch) Rx(roll)) as a quaternion."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def _times(a: Quaternion, b: Quaternion) -> Quaternion:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


@dataclass(frozen=True, slots=True)
class Link:
    """One joint's transform: where its child link is in its parent link."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: Quaternion


def arm_links(targets_deg: tuple[float, ...]) -> list[Link]:
    """The arm's links posed at the joint angles (J1..J6, degrees), as robot_state_publisher
    would from the URDF: each joint's origin, then its turn about its z axis."""
    links = []
    for (_, parent, child, xyz, rpy), angle in zip(ARM_CHAIN, targets_deg, strict=True):
        half = math.radians(angle) / 2
        turn = (0.0, 0.0, math.sin(half), math.cos(half))
        links.append(Link(parent, child, xyz, _times(_rpy(*rpy), turn)))
    return links


@dataclass(frozen=True, slots=True)
class FoxgloveFrame:
    """What one frame shows in Foxglove: its time and number, the filtered distance and
    each sensor's raw reading (a profile's sensors; NaN: none), n, s and the thresholds of
    the profile it ran under (None: not known, a log without its sidecar), the phase, and
    the joint targets sent (degrees, as the log has them)."""

    stamp_ns: int
    frame: int
    distance_cm: float
    each_raw_cm: tuple[float, ...]
    n: float
    s: float
    e_th: float | None
    e_th_eff: float | None
    e_max: float | None
    phase: str
    felt_phase: str
    motion: str
    intensity: float
    event: str
    targets_deg: tuple[float, ...]


def _range(distance_cm: float, clamp_cm: tuple[float, float]) -> dict[str, Any]:
    known = math.isfinite(distance_cm)
    return {
        "range_m": distance_cm / 100 if known else None,
        "distance_cm": distance_cm if known else None,
        "min_range_m": clamp_cm[0] / 100,
        "max_range_m": clamp_cm[1] / 100,
    }


def json_messages(
    values: FoxgloveFrame, clamp_cm: tuple[float, float]
) -> dict[str, tuple[str, dict[str, Any]]]:
    """A frame's JSON channels: topic -> (schema name, message)."""
    sec, nsec = divmod(values.stamp_ns, 1_000_000_000)
    head = {"timestamp": {"sec": sec, "nsec": nsec}, "frame": values.frame}
    ranges = {
        f"{RANGE}/{k}": ("avoidctl.Range", head | _range(raw, clamp_cm))
        for k, raw in enumerate(values.each_raw_cm, start=1)
    }
    return {
        RANGE: ("avoidctl.Range", head | _range(values.distance_cm, clamp_cm)),
        **ranges,
        DISLIKE: (
            "avoidctl.Dislike",
            head
            | {
                "s": values.s,
                "e_th": values.e_th,
                "e_th_eff": values.e_th_eff,
                "e_max": values.e_max,
            },
        ),
        MOMENTARY: ("avoidctl.Momentary", head | {"n": values.n}),
        PHASE: (
            "avoidctl.Phase",
            head
            | {
                "phase": values.phase,
                "felt_phase": values.felt_phase,
                "motion": values.motion,
                "intensity": values.intensity,
                "event": values.event,
            },
        ),
    }


def event_line(values: FoxgloveFrame) -> str | None:
    """What the events log says of a frame: an avoidance shown, or one felt but masked
    before an audience; None for a frame without one."""
    if values.event == "avoid":
        return f"frame {values.frame}: avoidance '{values.motion}' at {values.intensity:.2f}"
    if values.event == "masked":
        return f"frame {values.frame}: avoidance felt, masked as '{values.motion}'"
    return None


class FoxgloveChannels:
    """The channels on one SDK context, each created the first time it has a message (a
    profile's per-sensor ranges only with several sensors); a WebSocket server or an MCAP
    writer on the same context receives them."""

    def __init__(self, context: foxglove.Context, clamp_cm: tuple[float, float]) -> None:
        from foxglove.channels import FrameTransformsChannel, JointStatesChannel, LogChannel

        self._context = context
        self.clamp_cm = clamp_cm
        self._json: dict[str, foxglove.Channel] = {}
        self._joints = JointStatesChannel(JOINT_TARGETS, context=context)
        self._transforms = FrameTransformsChannel(TRANSFORMS, context=context)
        self._events = LogChannel(EVENTS, context=context)

    def _channel(self, topic: str, schema_name: str) -> foxglove.Channel:
        import foxglove

        if topic not in self._json:
            text = _json_text(JSON_SCHEMAS[schema_name])
            schema = foxglove.Schema(name=schema_name, encoding="jsonschema", data=text)
            self._json[topic] = foxglove.Channel(
                topic, schema=schema, message_encoding="json", context=self._context
            )
        return self._json[topic]

    def log(self, values: FoxgloveFrame) -> None:
        """The frame's messages, each with its frame's time as log time."""
        from foxglove.messages import (
            FrameTransform,
            FrameTransforms,
            JointState,
            JointStates,
            Quaternion,
            Timestamp,
            Vector3,
        )

        at = values.stamp_ns
        for topic, (schema_name, message) in json_messages(values, self.clamp_cm).items():
            self._channel(topic, schema_name).log(_json_text(message), log_time=at)
        stamp = Timestamp(*divmod(at, 1_000_000_000))
        joints = [
            JointState(name=name, position=math.radians(angle))
            for name, angle in zip(JOINT_NAMES, values.targets_deg, strict=True)
        ]
        self._joints.log(JointStates(timestamp=stamp, joints=joints), log_time=at)
        transforms = [
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=link.parent,
                child_frame_id=link.child,
                translation=Vector3(
                    x=link.translation[0], y=link.translation[1], z=link.translation[2]
                ),
                rotation=Quaternion(
                    x=link.rotation[0], y=link.rotation[1], z=link.rotation[2], w=link.rotation[3]
                ),
            )
            for link in arm_links(values.targets_deg)
        ]
        self._transforms.log(FrameTransforms(transforms=transforms), log_time=at)
        line = event_line(values)
        if line is not None:
            self.note(at, line)

    def note(self, stamp_ns: int, message: str) -> None:
        """A line of the events log (an avoidance; an experimenter's mark or note)."""
        from foxglove.messages import Log, LogLevel, Timestamp

        stamp = Timestamp(*divmod(stamp_ns, 1_000_000_000))
        entry = Log(timestamp=stamp, level=LogLevel.Info, message=message, name="avoidctl")
        self._events.log(entry, log_time=stamp_ns)


def _json_text(value: dict[str, Any]) -> bytes:
    """JSON as Foxglove reads it (a NaN is no JSON number: orjson writes null)."""
    return orjson.dumps(value)
