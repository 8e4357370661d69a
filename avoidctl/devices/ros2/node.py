"""The run as a ROS 2 node that ``ros2 node list`` and ``ros2 topic info -v`` show, told to
the domain as rmw_cyclonedds tells it (rmw_node.cpp, rmw_dds_common's graph cache):

- the participant's USER_DATA is ``enclave=/;`` (``dds.participant``);
- the DDS topic ``ros_discovery_info`` (no ``rt/`` prefix: rmw creates it outside ROS's
  name conventions), type ``rmw_dds_common/msg/ParticipantEntitiesInfo``, reliable,
  transient local, keep last 1, carries the participant's GID and, per node, its name,
  namespace and the GIDs of its readers and writers;
- a GID is the entity's 16-byte DDS GUID (to Humble, rmw_dds_common's Gid is 24 bytes:
  the GUID, then zeros).

A ROS 2 tool puts the two together: the participants and endpoints DDS discovers, and
which node each endpoint belongs to from ``ros_discovery_info``.
"""

from __future__ import annotations

import uuid
from typing import TYPE_CHECKING, Any

from avoidctl.devices.ros2.dds import endpoints, participant

if TYPE_CHECKING:
    from avoidctl.records.ros2_names import NodeName
    from avoidctl.records.ros2_topics import Distro

DISCOVERY_TOPIC = "ros_discovery_info"
GID_24_BYTES = frozenset({"foxy", "galactic", "humble"})  # rmw_dds_common 1.x


class Ros2Node:
    """The announcement of one node on ``domain``: ``announce`` names the readers and
    writers made so far, ``close`` says the node is gone (as rmw does when a node is
    destroyed, before its participant leaves)."""

    def __init__(self, domain: int, name: NodeName, distro: Distro) -> None:
        from cyclonedds.core import Policy, Qos
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic

        from avoidctl.devices.ros2 import messages as msg

        self.domain = domain
        self.name = name
        humble = distro.name in GID_24_BYTES
        self._gid: Any = msg.GidHumble if humble else msg.Gid
        self._node: Any = msg.NodeEntitiesInfoHumble if humble else msg.NodeEntitiesInfo
        self._info: Any = (
            msg.ParticipantEntitiesInfoHumble if humble else msg.ParticipantEntitiesInfo
        )
        qos = Qos(
            Policy.Reliability.Reliable(0),
            Policy.Durability.TransientLocal,
            Policy.History.KeepLast(1),
        )
        dds = participant(domain)
        self._writer: Any = DataWriter(dds, Topic(dds, DISCOVERY_TOPIC, self._info), qos=qos)

    def _as_gid(self, guid: uuid.UUID) -> Any:
        size = len(self._gid().data)
        return self._gid(data=list(guid.bytes.ljust(size, b"\0")))

    def announce(self) -> None:
        """The node with every reader and writer of the process on its domain."""
        found = endpoints(self.domain)
        node = self._node(
            node_namespace=self.name.namespace,
            node_name=self.name.name,
            reader_gid_seq=[self._as_gid(g) for g in found.readers],
            writer_gid_seq=[self._as_gid(g) for g in found.writers],
        )
        self._publish([node])

    def close(self) -> None:
        self._publish([])

    def _publish(self, nodes: list[Any]) -> None:
        gid = self._as_gid(participant(self.domain).guid)
        self._writer.write(self._info(gid=gid, node_entities_info_seq=nodes))
