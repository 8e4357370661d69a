"""Where a run's ROS 2 node sits in the ROS graph: its name and namespace (``--ros2-name``,
``--ros2-namespace``) and the names of what it publishes and reads, resolved as ROS 2
resolves a node's names: ``~/x`` is the node's own (``/avoidctl/x`` for node avoidctl in
``/``), ``x`` is in its namespace, ``/x`` is as written.

The frame topics (``/avoidctl/range`` ... of ``ros2_topics``) are the node's own; the
robot's standard topics (``joint_states``, ``tf_static``, ``diagnostics``) are in its
namespace, where ``robot_state_publisher``, RViz and the diagnostic aggregator of a robot
in that namespace look for them (``/joint_states`` ... in ``/``); so two robots on one
domain, in two namespaces, share no topic.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from avoidctl.errors import InputError, Problem

DEFAULT_NODE = "avoidctl"  # the node whose own names the frame topics' are
JOINT_STATES = "joint_states"
TF_STATIC = "tf_static"
DIAGNOSTICS = "diagnostics"
EVENTS = "~/events"
STOP = "~/stop"  # the stop input's name unless --ros2-stop gives another
BASE_FRAME = "g_base"  # the myCobot 280's base link in elephantrobotics' URDF
_PART = r"[A-Za-z_][A-Za-z0-9_]*"
_NODE_NAME = re.compile(rf"^{_PART}$")
_TOPIC = re.compile(rf"^(~/|/)?{_PART}(/{_PART})*$")
_NAMESPACE = re.compile(rf"^/?({_PART}(/{_PART})*)?$")


@dataclass(frozen=True, slots=True)
class NodeName:
    name: str
    namespace: str  # absolute: "/" or "/a/b"

    @property
    def full(self) -> str:
        """The node as ``ros2 node list`` shows it: ``/avoidctl``, ``/lab/robot``."""
        return self.within(self.name)

    def within(self, name: str) -> str:
        return f"{self.namespace.rstrip('/')}/{name}"

    def resolve(self, given: str, where: str) -> str:
        """``given`` as an absolute topic name; a name ROS 2 would refuse is the user's
        error, naming ``where`` it came from."""
        if not _TOPIC.match(given):
            raise InputError(
                Problem(
                    f"{given!r} is not a ROS 2 topic name (letters, digits and _ in parts "
                    "between /, none starting with a digit; ~/ for the node's own), "
                    "e.g. /hand_range",
                    field=where,
                )
            )
        if given.startswith("/"):
            return given
        if given.startswith("~/"):
            return f"{self.full}/{given[2:]}"
        return self.within(given)

    def own(self, topic: str) -> str:
        """A frame topic (named as node avoidctl's in ``/``) as this node's own."""
        return self.resolve("~/" + topic.removeprefix(f"/{DEFAULT_NODE}/"), "topic")


def node_name(name: str | None, namespace: str | None) -> NodeName:
    """The node of ``--ros2-name`` (default avoidctl) in ``--ros2-namespace`` (default
    ``/``; ``lab`` is ``/lab``), checked as ROS 2 checks them."""
    name = DEFAULT_NODE if name is None else name
    namespace = "/" if namespace is None else namespace
    if not _NODE_NAME.match(name):
        raise InputError(
            Problem(
                f"{name!r} is not a ROS 2 node name (letters, digits and _, not starting "
                "with a digit, no /), e.g. avoidctl",
                field="--ros2-name",
            )
        )
    if not _NAMESPACE.match(namespace):
        raise InputError(
            Problem(
                f"{namespace!r} is not a ROS 2 namespace (parts of letters, digits and _ "
                "between /, none starting with a digit), e.g. /lab",
                field="--ros2-namespace",
            )
        )
    return NodeName(name, "/" + namespace.strip("/"))


def sensor_topic(sensor: str) -> str:
    """The node's own Range topic of one of several sensors: ``~/range/left``; a name's
    ``-`` (which a profile allows and ROS 2 does not) is ``_``."""
    return "~/range/" + sensor.replace("-", "_")
