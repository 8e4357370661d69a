"""The loop's clock and its figures: absolute deadlines, overruns, per-frame costs."""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field
from typing import Any

from avoidctl.step.rate import FRAME_S


class Ticker:
    """Frame k starts at t0 + k * period on the monotonic clock: no drift. A frame whose
    work runs past the next deadline is an overrun (Timing counts it); when the loop
    falls a whole period behind, the missed deadlines are skipped and counted here,
    never silently stretched."""

    def __init__(self, period_s: float = FRAME_S) -> None:
        self.period_s = period_s
        self.t0 = 0.0
        self.index = -1
        self.skipped = 0

    def start(self) -> None:
        self.t0 = time.monotonic()
        self.index = -1

    def wait(self) -> tuple[float, float]:
        """Sleep until the next deadline; (deadline, actual start) in monotonic seconds."""
        self.index += 1
        deadline = self.t0 + self.index * self.period_s
        now = time.monotonic()
        if now < deadline:
            time.sleep(deadline - now)
            now = time.monotonic()
        elif now - deadline > self.period_s:
            behind = int((now - deadline) / self.period_s)
            self.skipped += behind
            self.index += behind
            deadline = self.t0 + self.index * self.period_s
        return deadline, now


def _percentile(values: list[float], q: float) -> float:
    if not values:
        return 0.0
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


@dataclass
class Timing:
    period_s: float = FRAME_S
    start_errors_s: list[float] = field(default_factory=list)
    work_s: list[float] = field(default_factory=list)
    latency_s: list[float] = field(default_factory=list)
    cpu_s: list[float] = field(default_factory=list)
    overruns: int = 0
    first_start: float | None = None
    last_start: float = 0.0

    def add(
        self, deadline: float, start: float, end: float, latency_s: float, cpu_s: float
    ) -> None:
        if self.first_start is None:
            self.first_start = start
        self.last_start = start
        self.start_errors_s.append(start - deadline)
        self.work_s.append(end - start)
        self.latency_s.append(latency_s)
        self.cpu_s.append(cpu_s)
        if end - deadline > self.period_s:
            self.overruns += 1

    @property
    def frames(self) -> int:
        return len(self.work_s)

    def achieved_hz(self) -> float:
        if self.first_start is None or self.frames < 2:
            return 0.0
        return (self.frames - 1) / (self.last_start - self.first_start)

    def worst_ms(self) -> float:
        return 1000 * max(self.work_s, default=0.0)

    def summary(self) -> dict[str, Any]:
        ms = 1000.0
        errors = [abs(e) for e in self.start_errors_s]
        return {
            "frames": self.frames,
            "achieved_hz": self.achieved_hz(),
            "period_error_median_ms": ms * statistics.median(errors) if errors else 0.0,
            "period_error_p99_ms": ms * _percentile(errors, 0.99),
            "period_error_max_ms": ms * max(errors, default=0.0),
            "overruns": self.overruns,
            "worst_frame_ms": self.worst_ms(),
            "latency_p50_ms": ms * _percentile(self.latency_s, 0.5),
            "latency_p99_ms": ms * _percentile(self.latency_s, 0.99),
            "cpu_per_frame_ms": ms * statistics.fmean(self.cpu_s) if self.cpu_s else 0.0,
            "cpu_share_of_core": statistics.fmean(self.cpu_s) / self.period_s
            if self.cpu_s
            else 0.0,
        }
