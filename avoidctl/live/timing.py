"""The loop's clock and its figures: absolute deadlines, overruns, per-frame costs."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from ddsketch import DDSketch

from avoidctl.step.rate import FRAME_S

SPIN_S = 0.0015  # the last stretch before a deadline, waited by spinning on the clock


class Ticker:
    """Frame k starts at t0 + k * period on the monotonic clock: no drift. A frame whose
    work runs past the next deadline is an overrun (Timing counts it); when the loop
    falls a whole period behind, the missed deadlines are skipped and counted here,
    never silently stretched.

    The wait for a deadline is a sleep to ``SPIN_S`` before it, then a spin on the
    clock until it: a sleep ends when the kernel's timer fires plus however long the
    scheduler takes to run the process again (0.1-0.3 ms on an idle machine, more on a
    busy one), while a spinning process is already running when the deadline comes.
    The spin costs at most ``SPIN_S`` of CPU a frame (1.5 % of a core), and a wait never
    returns before its deadline, whatever the sleep did. On a busy machine the process
    can be preempted while it spins, too: ``--realtime`` is what keeps it on time
    there (avoidctl.live.realtime; bench/load.py measures both)."""

    def __init__(self, period_s: float = FRAME_S) -> None:
        self.period_s = period_s
        self.t0 = 0.0
        self.index = -1
        self.skipped = 0

    def start(self) -> None:
        self.t0 = time.monotonic()
        self.index = -1

    def wait(self) -> tuple[float, float]:
        """Wait until the next deadline; (deadline, actual start) in monotonic seconds."""
        self.index += 1
        deadline = self.t0 + self.index * self.period_s
        now = time.monotonic()
        if now < deadline:
            if deadline - now > SPIN_S:
                time.sleep(deadline - now - SPIN_S)
            while (now := time.monotonic()) < deadline:
                pass
        elif now - deadline > self.period_s:
            behind = int((now - deadline) / self.period_s)
            self.skipped += behind
            self.index += behind
            deadline = self.t0 + self.index * self.period_s
        return deadline, now

    def slack_s(self) -> float:
        """The time left before the next deadline (negative when it has passed)."""
        return self.t0 + (self.index + 1) * self.period_s - time.monotonic()


class Stream:
    """One figure over every frame of a run in constant memory and per-frame time, however
    long the run (an installation runs for days: 864,000 frames a day): the exact count,
    mean and maximum, and quantiles from a DDSketch, within 1 % of the true value."""

    def __init__(self) -> None:
        self._sketch = DDSketch(relative_accuracy=0.01)
        self.count = 0
        self.total = 0.0
        self.peak = 0.0

    def add(self, value: float) -> None:
        self._sketch.add(value)
        self.count += 1
        self.total += value
        self.peak = max(self.peak, value)

    def quantile(self, q: float) -> float:
        if not self.count:
            return 0.0
        found = self._sketch.get_quantile_value(q)
        return min(float(found), self.peak) if found is not None else 0.0

    def mean(self) -> float:
        return self.total / self.count if self.count else 0.0


@dataclass
class Timing:
    """The loop's figures, kept as running figures: adding a frame and reading them costs
    the same at the millionth frame as at the first."""

    period_s: float = FRAME_S
    start_errors_s: Stream = field(default_factory=Stream)  # |start - deadline|
    work_s: Stream = field(default_factory=Stream)
    latency_s: Stream = field(default_factory=Stream)
    cpu_s: Stream = field(default_factory=Stream)
    overruns: int = 0
    first_start: float | None = None
    last_start: float = 0.0

    def add(
        self, deadline: float, start: float, end: float, latency_s: float, cpu_s: float
    ) -> None:
        if self.first_start is None:
            self.first_start = start
        self.last_start = start
        self.start_errors_s.add(abs(start - deadline))
        self.work_s.add(end - start)
        self.latency_s.add(latency_s)
        self.cpu_s.add(cpu_s)
        if end - deadline > self.period_s:
            self.overruns += 1

    @property
    def frames(self) -> int:
        return self.work_s.count

    def achieved_hz(self) -> float:
        if self.first_start is None or self.frames < 2:
            return 0.0
        return (self.frames - 1) / (self.last_start - self.first_start)

    def worst_ms(self) -> float:
        return 1000 * self.work_s.peak

    def summary(self) -> dict[str, Any]:
        ms = 1000.0
        errors = self.start_errors_s
        return {
            "frames": self.frames,
            "achieved_hz": self.achieved_hz(),
            "period_error_median_ms": ms * errors.quantile(0.5),
            "period_error_p99_ms": ms * errors.quantile(0.99),
            "period_error_max_ms": ms * errors.peak,
            "overruns": self.overruns,
            "worst_frame_ms": self.worst_ms(),
            "latency_p50_ms": ms * self.latency_s.quantile(0.5),
            "latency_p99_ms": ms * self.latency_s.quantile(0.99),
            "cpu_per_frame_ms": ms * self.cpu_s.mean(),
            "cpu_share_of_core": self.cpu_s.mean() / self.period_s,
        }
