"""A run on ROS 2 as a node: what it publishes besides each frame (its events, once a
second its health) and its stop input, gathered so the loop has one thing to call.

A run is a node whenever it meets ROS 2 (``--ros2``, ``--sensor ros2:...``, ``--audience
ros2:...``): it is announced (``ros2 node list``) and it reads its stop input; only
``--ros2`` publishes.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from avoidctl.analysis.replay.summary import Avoidance, Summary
from avoidctl.devices.ros2.node import Ros2Node
from avoidctl.devices.ros2.sink import ERROR, OK, WARN, Diagnosis, Ros2FrameSink
from avoidctl.devices.ros2.stop import Ros2Stop
from avoidctl.devices.sensor import LineStats
from avoidctl.live.keys import Keys
from avoidctl.live.sensor_watch import SilenceWatch
from avoidctl.live.timing import Ticker, Timing
from avoidctl.records.ros2_topics import Event
from avoidctl.step.envelope import Command
from avoidctl.step.model import Frame

DIAGNOSE_EVERY_S = 1.0


@dataclass
class EventFeed:
    """The run's events since the frame before (``Event``: kind, frame, time_s, details,
    as an export's MCAP has them): the avoidances felt, shown and masked (as the summary
    keeps them), the experimenter's marks, notes and audience changes (as the sidecar
    keeps them), and the sensor going stale, fresh or lost."""

    _seen: Counter[str] = field(default_factory=Counter)

    def new(self, summary: Summary, keys: Keys, silence: SilenceWatch) -> list[Event]:
        kinds: dict[str, list[Any]] = {
            "felt": summary.felt,
            "avoidance": summary.avoidances,
            "masked": summary.masked,
            "mark": keys.marks,
            "note": keys.notes,
            "audience": keys.audience_changes,
            "sensor": silence.events,
        }
        found = []
        for kind, items in kinds.items():
            for item in items[self._seen[kind] :]:
                fields = dict(item.as_json() if isinstance(item, Avoidance) else item)
                frame, time_s = fields.pop("frame"), fields.pop("time_s")
                found.append(Event(kind, frame, time_s, fields))
            self._seen[kind] = len(items)
        return found


@dataclass
class NodeRun:
    node: Ros2Node
    stop: Ros2Stop
    sink: Ros2FrameSink | None
    sensor_port: str
    arm_port: str
    stats: LineStats = field(default_factory=LineStats)  # the sensor's, once it is open
    events: EventFeed = field(default_factory=EventFeed)
    _overruns: int = 0
    _next_diagnosis: float = 0.0

    def publish(
        self, started_at: float, frame: Frame, command: Command, each: Any, measured: Any
    ) -> None:
        """With --ros2, the frame as the sink publishes it: each sensor's raw reading of
        several (the frame log's, 1 x sensors), the arm's angles measured since."""
        if self.sink is not None:
            cm = () if each is None else [float(v) for v in each[0]]
            self.sink.publish(started_at, frame, command, cm, measured)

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
        """The frame's events, and (at most once a second) the run's health; ``lost_since``:
        when the sensor's port went, while it is reopened (the arm held at neutral)."""
        if self.sink is None:
            return
        self.sink.publish_events(self.events.new(summary, keys, silence))
        now = time.monotonic()
        if now < self._next_diagnosis:
            return
        self._next_diagnosis = now + DIAGNOSE_EVERY_S
        late = timing.overruns > self._overruns  # since the last diagnosis
        self._overruns = timing.overruns
        sensor_lost = lost_since is not None
        sensor_level = ERROR if sensor_lost else WARN if silence.stale else OK
        sensor_said = "lost: reopening its port" if sensor_lost else silence.panel(time_s).lower()
        self.sink.diagnose(
            now,
            [
                Diagnosis(
                    "loop",
                    WARN if late else OK,
                    f"{timing.achieved_hz():.2f} Hz, worst frame {timing.worst_ms():.1f} ms",
                    values={
                        "rate_hz": f"{timing.achieved_hz():.3f}",
                        "worst_frame_ms": f"{timing.worst_ms():.3f}",
                        "overruns": str(timing.overruns),
                        "skipped_deadlines": str(ticker.skipped),
                        "frames": str(summary.frames),
                    },
                ),
                Diagnosis(
                    "sensor",
                    sensor_level,
                    sensor_said or "fresh",
                    self.sensor_port,
                    {k: str(v) for k, v in self.stats.as_json().items()},
                ),
                self._arm(sensor_lost),
            ],
        )

    def _arm(self, held: bool) -> Diagnosis:
        if self.arm_port == "none":
            return Diagnosis("arm", OK, "no arm (--arm none): nothing moves", self.arm_port)
        if held:
            return Diagnosis("arm", ERROR, "held at neutral: the sensor is lost", self.arm_port)
        return Diagnosis("arm", OK, "following the model", self.arm_port)

    def close(self) -> None:
        self.node.close()
