"""Where each frame goes besides its log: the ROS 2 node and the Foxglove server, either
or both absent. The loop makes one call a frame for all of them, so that a new outlet is
one more field here, not one more branch in the loop."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from avoidctl.analysis.replay.summary import Summary
from avoidctl.devices.arm import Arm
from avoidctl.devices.foxglove_sink import FoxgloveSink
from avoidctl.live.keys import Keys
from avoidctl.live.ros2_node import NodeRun
from avoidctl.live.sensor_watch import SilenceWatch
from avoidctl.live.timing import Ticker, Timing
from avoidctl.step.envelope import Command
from avoidctl.step.model import Frame
from avoidctl.step.params import Params


@dataclass
class Outlets:
    node: NodeRun | None = None
    foxglove: FoxgloveSink | None = None

    def stop_asked(self) -> bool:
        """The run was asked to stop from outside (a std_msgs/Empty on the node's stop)."""
        return self.node is not None and self.node.stop.asked()

    def publish(
        self,
        started_at: float,
        frame: Frame,
        command: Command,
        each: Any,
        arm: Arm,
        params: Params,
        keys: Keys,
    ) -> None:
        """The frame that started at ``started_at``, the targets sent for it, each sensor's
        raw reading (None for one sensor), the arm's angles measured since (asked for only
        when the node publishes them), the profile's thresholds and the experimenter's
        keys (their marks and notes so far, read only for Foxglove)."""
        if self.node is not None:
            self.node.publish(started_at, frame, command, each, arm.take_measured())
        if self.foxglove is not None:
            self.foxglove.publish(started_at, frame, command, each, params, keys.record())

    def after_frame(
        self,
        time_s: float,
        summary: Summary,
        keys: Keys,
        silence: SilenceWatch,
        timing: Timing,
        ticker: Ticker,
        lost_since: float | None,
    ) -> None:
        """The node's events and health after the frame (``NodeRun.after_frame``)."""
        if self.node is not None:
            self.node.after_frame(time_s, summary, keys, silence, timing, ticker, lost_since)

    def close(self) -> None:
        if self.foxglove is not None:
            self.foxglove.close()
        if self.node is not None:
            self.node.close()
