"""A sensor that has gone quiet, noticed: the frames since its last reading, so that a run
never goes on reacting to nobody while the sensor is silent (unplugged mid-cable, a
crashed sketch, a ROS 2 publisher that stopped).

A reading is any line that parses (no echo included) or any ROS 2 message: the source's
line counts tell. Stale after the profile's ``sensor.stale_after_s`` (shown, and kept as
an event for the sidecar), fresh again at the next reading, lost after ``lost_after_s``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from avoidctl.config.sensors import SensorTimeouts
from avoidctl.devices.sensor import LineStats

Change = Literal["stale", "fresh", "lost"]


@dataclass
class SilenceWatch:
    timeouts: SensorTimeouts
    events: list[dict[str, Any]] = field(default_factory=list)
    stale: bool = False
    _heard: int = 0
    _bad: int = 0
    _last_s: float = 0.0

    def frame(
        self, time_s: float, frame: int, stats: LineStats, silence: Callable[[], str]
    ) -> Change | None:
        """What changed at this frame, from the source's counts: the sensor went stale,
        came back, or is lost (``silence`` says why nothing comes, asked only then)."""
        heard = stats.readings + stats.no_echo
        if heard != self._heard:
            was_stale, self.stale = self.stale, False
            if was_stale:
                self._event("sensor fresh", frame, time_s)
            self._heard, self._bad, self._last_s = heard, stats.bad, time_s
            return "fresh" if was_stale else None
        quiet = time_s - self._last_s
        if quiet >= self.timeouts.lost_after_s:
            self._event("sensor lost", frame, time_s, self.why(stats, silence))
            return "lost"
        if not self.stale and quiet >= self.timeouts.stale_after_s:
            self.stale = True
            self._event("sensor stale", frame, time_s, self.why(stats, silence))
            return "stale"
        return None

    def said(self, change: Change, port: str) -> str:
        """The newest change in words: for the view, or (lost) for standard error."""
        event = self.events[-1]
        quiet, why = event["quiet_s"], event.get("why", "")
        if change == "fresh":
            return f"sensor fresh again after {quiet:g} s"
        if change == "stale":
            return f"sensor stale: no reading for {quiet:g} s ({why})"
        return (
            f"the sensor on {port} sent no reading for {quiet:g} s ({why}); the arm goes to neutral"
        )

    def lost_reason(self) -> str:
        """Why the run ended, for its sidecar, once the sensor is lost."""
        return f"sensor lost: no reading for {self.events[-1]['quiet_s']:g} s"

    def panel(self, time_s: float) -> str:
        """The live view's word on it: empty while the sensor is fresh."""
        return f"STALE, no reading for {time_s - self._last_s:.1f} s" if self.stale else ""

    def why(self, stats: LineStats, silence: Callable[[], str]) -> str:
        """Lines that came and did not parse, else what the source knows."""
        bad = stats.bad - self._bad
        if bad:
            return f"{bad} lines, none a reading (the last: {stats.last_bad!r})"
        return silence()

    def _event(self, what: str, frame: int, time_s: float, why: str = "") -> None:
        quiet = round(time_s - self._last_s, 3)
        self.events.append(
            {"event": what, "frame": frame, "time_s": round(time_s, 3), "quiet_s": quiet}
            | ({"why": why} if why else {})
        )
