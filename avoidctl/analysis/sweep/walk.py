"""The sweep's refire walk: a chunk's combinations over a stretch of frames, visiting only
the frames where an avoidance fires, not every frame.

With refire (no discharge) s does not depend on the avoidances, so it is one series for
all the combinations that share a curve of n, a decay and an approach factor: computed
once for each (``decayed_sums``, bit for bit the scalar step's). What remains of each
combination is where its avoidances fire: the first frame at or after the end of the
last one where s exceeds its tolerance. That is found for every combination at once by
descending a table of s's maxima over 1, 2, 4, ... frames (a sparse table), one round a
fire. Its endurance frames are those of the stretch where s is above its idle floor
(counted by a binary search in each series's s sorted), less those inside its avoidances
(counted for all of a round's avoidances at once, a frame of each at a time). The
figures are those of the frame-by-frame step (``simulate._step``), which a discharge
still needs, as does a chunk with too little room for a stretch's tables.

A fit asks only for each combination's first avoidance (``first_only``): the walk stops
at it, and the other figures are not made.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from avoidctl.analysis.sweep.distinct import distinct_rows
from avoidctl.analysis.sweep.figures import Figures, Lookup, avoidance_frames, crossing_fraction
from avoidctl.step.recurrence import decayed_sums

WALK_BYTES = 64 << 20  # the most a stretch's tables take of a chunk's room
LEAST_SPAN = 32  # frames a stretch: with room for fewer, the chunk is stepped frame by frame


def stretch_bytes(frames: int, series: int) -> int:
    """What a stretch of ``frames`` takes: for each series its n, its s sorted, and the
    table of maxima of s (one level for each power of two, and a row of +inf past the
    end). A combination's own arrays are within its CHUNK_BYTES, as the step's are."""
    return 8 * (frames + 1) * series * (frames.bit_length() + 2)


def span(frames: int, series: int, room: float) -> int:
    """The most frames (halving from ``frames``) whose stretch fits in ``room`` bytes."""
    most = frames
    while most > 1 and stretch_bytes(most, series) > min(room, WALK_BYTES):
        most //= 2
    return most


def refire_walk(
    figures: Figures,
    cols: dict[str, np.ndarray],
    idx: np.ndarray,
    lookup: Lookup,
    done: int,
    progress: Callable[[int], None] | None,
    room: float,
) -> bool:
    """The frames of one block for the combinations ``idx`` (none with a discharge), as
    ``simulate._step`` steps them; False, having done nothing, when ``room`` (bytes) holds
    too few frames a stretch for the walk to pay."""
    speeds = "approach_gain" in cols and bool(cols["approach_gain"][idx].any())
    keys = [lookup.local.astype(float), cols["decay"][idx]]
    if speeds:
        keys += [cols["approach_gain"][idx], cols["approach_ref_cm_s"][idx]]
    series, head = distinct_rows(np.column_stack(keys))
    frames = len(lookup.rows)
    most = span(frames, len(head), room)
    if most < min(LEAST_SPAN, frames):
        return False
    walk = _Walk(figures, cols, idx, lookup, head, series.reshape(-1), speeds)
    for at in range(0, frames, most):
        end = min(at + most, frames)
        walk.stretch(at, end, done)
        if progress is not None:
            progress((end - at) * len(idx))
    walk.keep(figures, idx)
    return True


class _Walk:
    """A chunk's settings, series and state over the stretches of one block."""

    def __init__(
        self,
        figures: Figures,
        cols: dict[str, np.ndarray],
        idx: np.ndarray,
        lookup: Lookup,
        head: np.ndarray,
        series: np.ndarray,
        speeds: bool,
    ) -> None:
        self.lookup, self.series = lookup, series
        self.first_only = figures.fraction is not None
        self.curve = lookup.local[head]
        self.decay = cols["decay"][idx][head]
        self.gain = cols["approach_gain"][idx][head] if speeds else None
        self.ref = cols["approach_ref_cm_s"][idx][head] if speeds else None
        self.tolerance, self.max_dislike = cols["tolerance"][idx], cols["max_dislike"][idx]
        self.floor = cols["idle_floor"][idx]
        self.speed = [cols[k][idx] for k in ("speed_min", "speed_max", "speed_gain", "speed_cap")]
        self.total_s = cols["total_s"][idx]
        self.s = figures.s[idx][head]  # one s a series: its combinations' are the same
        self.until, self.first = figures.until[idx], figures.first[idx]
        self.avoid_count, self.intensity_sum = figures.avoid_count[idx], figures.intensity_sum[idx]
        self.endurance = figures.endurance[idx]
        self.fraction = None if figures.fraction is None else figures.fraction[idx]

    def _n(self, at: int, end: int) -> np.ndarray:
        """n of frames at..end for each series, as the step makes it."""
        rows = self.lookup.rows[at:end]
        if self.lookup.n_of is not None:
            n = np.broadcast_to(self.lookup.n_of[rows][:, None], (len(rows), len(self.curve)))
        else:
            n = self.lookup.table[rows[:, None], self.curve[None, :]]
        if self.gain is not None:  # as the model: n * (1 + k * v / v_ref)
            v = self.lookup.speeds[at:end, None]
            n = n * (1.0 + self.gain[None, :] * v / self.ref)
        return n

    def stretch(self, at: int, end: int, done: int) -> None:
        """Frames at..end of the block (frame numbers done + 1 + at ...)."""
        count, width = end - at, len(self.s)
        levels = count.bit_length()
        table = np.empty((levels, count + 1, width))
        table[0, :count] = decayed_sums(self._n(at, end), self.decay, self.s)
        table[0, count] = np.inf
        for j in range(1, levels):  # the max over 2**j frames from each
            h = 1 << (j - 1)
            np.maximum(
                table[j - 1, : count + 1 - h], table[j - 1, h:], out=table[j, : count + 1 - h]
            )
            table[j, count + 1 - h :] = np.inf
        s = _Stretch(table.reshape(levels, -1), count, width, done + 1 + at)
        local = np.maximum(self.until - s.first_frame, 0).astype(np.int64)
        if not self.first_only:  # above the floor, but not inside the avoidance carried on
            ordered = np.sort(table[0, :count], axis=0).reshape(-1)
            above = count - _at_most(ordered, count, width, self.series, self.floor)
            carried = np.minimum(local, count)
            self.endurance += above - s.above(
                np.zeros_like(carried), carried, self.series, self.floor
            )
        active = np.flatnonzero((local < count) & ((self.first == 0) | (not self.first_only)))
        while active.size:
            tol = self.tolerance[active]
            cell = local[active] * width + self.series[active]
            for j in range(levels - 1, -1, -1):  # skip each span of 2**j frames all <= tol
                np.add(cell, (1 << j) * width, out=cell, where=s.levels[j].take(cell) <= tol)
            hit = (cell < count * width) & (s.levels[0].take(cell) > tol)
            active, cell, tol = active[hit], cell[hit], tol[hit]
            if not active.size:
                break
            local[active] = ends = self._fire(active, cell // width, tol, s)
            active = active[ends < count] if not self.first_only else active[:0]
        self.s = table[0, count - 1].copy()

    def _fire(self, at: np.ndarray, pos: np.ndarray, tol: np.ndarray, s: _Stretch) -> np.ndarray:
        """The avoidances of combinations ``at``, at ``pos`` in the stretch ``s``; where in
        it each one ends."""
        sig = self.series[at]
        s_at = s.levels[0].take(pos * s.width + sig)
        new = self.first[at] == 0
        if self.fraction is not None:  # from s the frame before (or the stretch before)
            before = s.levels[0].take(np.maximum(pos - 1, 0) * s.width + sig)
            before = np.where(pos > 0, before, self.s[sig])
            self.fraction[at[new]] = crossing_fraction(before[new], s_at[new], tol[new])
        intensity = np.minimum(s_at / self.max_dislike[at], 1.0)
        speed_min, speed_max, speed_gain, speed_cap = (column[at] for column in self.speed)
        frames = avoidance_frames(
            speed_min, speed_max, speed_gain, speed_cap, self.total_s[at], intensity
        )
        self.until[at] = (s.first_frame + pos) + frames
        self.intensity_sum[at] += intensity
        self.avoid_count[at] += 1
        self.first[at[new]] = s.first_frame + pos[new]
        ends: np.ndarray = pos + frames.astype(np.int64)
        if not self.first_only:  # the frames from the fire to its end are not endurance
            self.endurance[at] -= s.above(pos, np.minimum(ends, s.count), sig, self.floor[at])
        return ends

    def keep(self, figures: Figures, idx: np.ndarray) -> None:
        """The chunk's figures back into the log's."""
        figures.s[idx], figures.until[idx] = self.s[self.series], self.until
        figures.first[idx], figures.avoid_count[idx] = self.first, self.avoid_count
        figures.intensity_sum[idx], figures.endurance[idx] = self.intensity_sum, self.endurance
        if self.fraction is not None:
            figures.fraction[idx] = self.fraction  # type: ignore[index]


class _Stretch:
    """A stretch's s: ``levels[j]`` the max of s over 2**j frames from each (frames x
    series, flattened; +inf where they would run past the end); frame numbers from
    ``first_frame``."""

    def __init__(self, levels: np.ndarray, count: int, width: int, first_frame: int) -> None:
        self.levels, self.count, self.width, self.first_frame = levels, count, width, first_frame

    def above(
        self, starts: np.ndarray, ends: np.ndarray, series: np.ndarray, floor: np.ndarray
    ) -> np.ndarray:
        """For each i, the frames starts[i]..ends[i] whose s of ``series[i]`` is above
        ``floor[i]``: the longest first, a frame of each at a time."""
        lengths = ends - starts
        order = np.argsort(-lengths, kind="stable")
        lengths, floor = lengths[order], floor[order]
        cells = starts[order] * self.width + series[order]
        longer = np.searchsorted(-lengths, -np.arange(int(lengths[0]) if len(order) else 0))
        found = np.zeros(len(order), dtype=np.int64)
        for d, many in enumerate(longer.tolist()):  # the d-th frame of those that long
            found[:many] += self.levels[0][d * self.width :].take(cells[:many]) > floor[:many]
        out = np.empty_like(found)
        out[order] = found
        return out


def _at_most(
    ordered: np.ndarray, count: int, width: int, series: np.ndarray, value: np.ndarray
) -> np.ndarray:
    """For each i, how many of the ``count`` sorted s of ``series[i]`` (``ordered``:
    frames x series, flattened) are at most ``value[i]``: a binary search for all at once."""
    found = np.zeros(len(series), dtype=np.int64)
    for j in range(count.bit_length() - 1, -1, -1):
        probe = found + (1 << j) - 1
        inside = probe < count
        cell = np.minimum(probe, count - 1) * width + series
        found += np.where(inside & (ordered.take(cell) <= value), 1 << j, 0)
    return found
