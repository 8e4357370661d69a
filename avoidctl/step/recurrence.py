"""s_t = n_t + c*s_{t-1} over a block, bit for bit as the frame-by-frame loop gives it.

A compiled linear filter (``scipy.signal.lfilter``) computes the same values, but importing
scipy.signal takes 0.6-0.9 s, more than this recurrence costs a whole 1M-frame replay;
and no vector formula (powers of c, prefix sums) rounds as the loop does. What makes a
log cheap is that most of its frames are outside the personal space, where n is 0: there
s_t = 0 + c*s_{t-1}, a running product that ``np.multiply.accumulate`` computes with the
very same multiplications. Only the frames with some dislike go through the loop.
"""

from __future__ import annotations

from itertools import accumulate

import numpy as np

MIN_RUN = 32  # shorter runs of n = 0 stay in the loop: a run costs a few numpy calls


def decayed_sum(n: np.ndarray, decay: float, initial: float) -> np.ndarray:
    """s for each n, from s = ``initial`` before the first: exactly the values of
    ``list(accumulate(n, lambda s, x: x + decay * s, initial=initial))[1:]``."""
    values = np.asarray(n, dtype=float)
    out = np.empty(len(values))
    s, at = initial, 0
    for start, stop in _idle_runs((values == 0.0) & ~np.signbit(values)):
        if start > at:  # frames with some dislike (and short pauses): the loop itself
            part = list(
                accumulate(values[at:start].tolist(), lambda s, x: x + decay * s, initial=s)
            )
            out[at:start] = part[1:]
            s = part[-1]
        if stop > start:  # 0.0 + c*s: the product, and + 0.0 as the loop adds it (-0.0 -> 0.0)
            factors = np.full(stop - start, decay)
            factors[0] = decay * s
            out[start:stop] = np.multiply.accumulate(factors) + 0.0
            s = float(out[stop - 1])
        at = stop
    return out


def decayed_sums(n: np.ndarray, decay: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """``decayed_sum`` of each column of ``n`` (frames x series) with its own ``decay``
    and ``initial``, bit for bit: a row where every series has n = +0 is one of a run
    computed as the product, the others a frame at a time for all the series at once."""
    values = np.asarray(n, dtype=float)
    out = np.empty(values.shape)
    s, at = np.array(initial, dtype=float), 0
    scaled = np.empty(len(s))
    for start, stop in _idle_runs(((values == 0.0) & ~np.signbit(values)).all(axis=1)):
        for t in range(at, start):  # some dislike: x + c*s, for every series
            np.multiply(decay, s, out=scaled)
            s = np.add(values[t], scaled, out=out[t])
        if stop > start:  # 0.0 + c*s: the product, and + 0.0 as the loop adds it
            factors = np.empty((stop - start, len(s)))
            factors[0], factors[1:] = decay * s, decay
            out[start:stop] = np.multiply.accumulate(factors, axis=0) + 0.0
            s = out[stop - 1]
        at = stop
    return out


def _idle_runs(idle: np.ndarray) -> list[list[int]]:
    """[start, stop) of each run of at least MIN_RUN frames of ``idle`` (n = +0.0 only:
    0.0 + y is y), then [end, end]: the stretches computed as a product, in order."""
    edges = np.zeros(len(idle) + 2, dtype=np.int8)
    edges[1:-1] = idle
    runs = np.flatnonzero(np.diff(edges)).reshape(-1, 2)
    return [*runs[runs[:, 1] - runs[:, 0] >= MIN_RUN].tolist(), [len(idle), len(idle)]]
