"""The loop's clock and its running figures: a wait never returns before its deadline
and skips whole missed periods, counted; the figures are the same numbers as computed
from every frame kept, to within the sketch's 1 %, in a memory that does not grow."""

from __future__ import annotations

import random
import statistics
import time

import pytest

from avoidctl.live import timing
from avoidctl.live.timing import Stream, Ticker, Timing


def exact_quantile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_running_figures_match_the_figures_of_every_frame(seed: int) -> None:
    rng = random.Random(seed)
    values = [rng.lognormvariate(-7, 1.5) for _ in range(20_000)] + [0.0] * 50
    stream = Stream()
    for v in values:
        stream.add(v)
    assert stream.count == len(values) and stream.peak == max(values)
    assert stream.mean() == pytest.approx(statistics.fmean(values), rel=1e-9)
    for q in (0.5, 0.9, 0.99):
        assert stream.quantile(q) == pytest.approx(exact_quantile(values, q), rel=0.021)


def test_an_empty_run_has_zero_figures() -> None:
    summary = Timing().summary()
    assert summary["frames"] == 0 and summary["period_error_p99_ms"] == 0.0
    assert summary["worst_frame_ms"] == 0.0 and summary["cpu_per_frame_ms"] == 0.0


def test_a_long_run_keeps_its_figures_in_a_bounded_memory() -> None:
    """A day of frames (864,000) holds no more state than a minute's: the sketch's bins
    follow the spread of the values, not their number."""

    def bins_after(frames: int) -> int:
        timing = Timing()
        rng = random.Random(4)
        for k in range(frames):
            deadline = k * 0.1
            start = deadline + rng.uniform(0, 0.002)
            timing.add(deadline, start, start + rng.uniform(0.0002, 0.003), 0.001, 0.0003)
        sketch = timing.work_s._sketch
        return int(sketch._store.length()) + int(sketch._negative_store.length())

    assert bins_after(200_000) <= bins_after(600) + 8


class EarlyClock:
    """A monotonic clock whose sleeps end early (as a sleep may, by the timer's slack or a
    signal), and that moves on a microsecond each time it is read."""

    def __init__(self) -> None:
        self.now = 100.0
        self.reads = 0

    def monotonic(self) -> float:
        self.now += 1e-6
        self.reads += 1
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += 0.7 * seconds


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> EarlyClock:
    fake = EarlyClock()
    monkeypatch.setattr(timing.time, "monotonic", fake.monotonic)
    monkeypatch.setattr(timing.time, "sleep", fake.sleep)
    return fake


def test_a_wait_never_returns_before_its_deadline_even_when_sleep_ends_early(
    clock: EarlyClock,
) -> None:
    ticker = Ticker(0.1)
    ticker.start()
    for k in range(50):
        deadline, start = ticker.wait()
        assert deadline == pytest.approx(ticker.t0 + k * 0.1)
        assert start >= deadline
    assert ticker.skipped == 0


def test_a_wait_on_the_real_clock_never_returns_before_its_deadline() -> None:
    ticker = Ticker(0.004)
    ticker.start()
    for _ in range(40):
        deadline, start = ticker.wait()
        assert start >= deadline and time.monotonic() >= deadline


def test_a_loop_a_period_behind_skips_and_counts_the_missed_deadlines(clock: EarlyClock) -> None:
    ticker = Ticker(0.1)
    ticker.start()
    ticker.wait()
    clock.now += 0.355  # the first frame's work took 3.5 periods
    deadline, start = ticker.wait()
    assert ticker.skipped == 2 and ticker.index == 3
    assert deadline == pytest.approx(ticker.t0 + 0.3) and start > deadline
    assert ticker.slack_s() == pytest.approx(ticker.t0 + 0.4 - clock.now, abs=1e-5)
    clock.now += 0.08  # late by less than a period: an overrun, not a skip
    assert ticker.wait()[0] == pytest.approx(ticker.t0 + 0.4) and ticker.skipped == 2
    assert ticker.slack_s() < 0.1
