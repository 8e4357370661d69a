"""The loop's running figures: the same numbers as computed from every frame kept, to
within the sketch's 1 %, in a memory that does not grow with the run."""

from __future__ import annotations

import random
import statistics

import pytest

from avoidctl.live.timing import Stream, Timing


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
