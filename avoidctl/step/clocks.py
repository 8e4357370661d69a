"""The motion generator's clocks for a block of frames, all frames at once.

Each frame's clocks depend on the frame before: the endurance clock tau adds a step at
a tempo set by the amplitude (and restarts at 0 while the robot rests), the avoidance
clock adds its step from the frame its action fired, and a cross-fade of ``fade_frames``
starts wherever the source of the target changes (but not for an endurance starting
with the arm at rest). Frame by frame that is a Python loop over every frame; here the
discrete part (where the fades start) is decided over the few frames where a phase
changes or an action fires, and the sums run as numpy's ``cumsum``, which adds left to
right as the loop does: the clocks are the loop's to the bit (a test holds them equal to
the frame-by-frame loop's).

A frame at rest (idle after idle, no fade playing) is skipped, as the loop skips it:
its clocks read 0 and its fade weight NaN, and it leaves the state as it was.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from avoidctl.step.curve import min_jerk
from avoidctl.step.phases import AVOIDANCE, ENDURANCE, IDLE
from avoidctl.step.rate import FRAME_S


class Action(Protocol):
    """A one-shot's clock: its playback rate and speed at an intensity."""

    def time_scale(self, intensity: float) -> float: ...

    def speed(self, intensity: float) -> int: ...


@dataclass(frozen=True, slots=True)
class Held:
    """The clocks' state between frames: the source's phase code, the endurance clock and
    amplitude, the avoidance clock with its rate and speed, the fade's frames left."""

    source: int
    tau: float
    amplitude: float
    avoid_t: float
    avoid_scale: float
    avoid_speed: int
    blend_left: int


@dataclass
class Clocks:
    """Each frame's clocks (see the module), the frames where a fade starts, and the
    state after the last frame."""

    amplitude: np.ndarray
    tau: np.ndarray
    avoid_t: np.ndarray
    avoid_speed: np.ndarray
    weight: np.ndarray  # the cross-fade's weight, NaN where none plays
    fades: list[int]
    held: Held


def run_clocks(
    held: Held,
    at_rest: bool,
    frames: tuple[np.ndarray, np.ndarray, np.ndarray],
    tempos: Callable[[np.ndarray], np.ndarray],
    action: Callable[[int], Action],
    fade_frames: int,
) -> Clocks:
    """The clocks of frames (``phase``, ``fired``, ``intensity`` columns) from ``held``;
    ``at_rest``: the arm wants neutral before the first frame, with no fade under way;
    ``tempos``: the endurance tempo at each amplitude; ``action``: the one-shot a phase
    code plays."""
    assert fade_frames > 1, "a frame after a fade's first is never at rest"
    phase, fired, levels = frames
    count = len(phase)
    index = np.arange(count)
    prev = np.empty(count, dtype=phase.dtype)
    prev[0], prev[1:] = held.source, phase[:-1]
    idle_pair = (phase == IDLE) & (prev == IDLE)
    first_may_rest = held.tau == 0.0 and held.amplitude == 0.0
    fades = _fades(held, at_rest, phase, prev, fired, fade_frames, first_may_rest)
    # the fade's frames left at each frame's start (before one starting there)
    last = np.full(count, -1)
    last[fades] = fades
    last = np.maximum.accumulate(last)
    before = np.empty(count, dtype=np.int64)
    before[0], before[1:] = -1, last[:-1]
    left = np.where(
        before >= 0,
        np.maximum(fade_frames - (index - before), 0),
        np.maximum(held.blend_left - index, 0),
    )
    skipped = idle_pair & (left == 0)
    if not first_may_rest:
        skipped[0] = False
    left[fades] = fade_frames
    weight = np.full(count, math.nan)
    playing = left > 0
    weight[playing] = min_jerk(1.0 - (left[playing] - 1) / fade_frames)
    # the amplitude: set by each frame before a one-shot, held while one plays
    sets = (phase < AVOIDANCE) & ~skipped
    amplitude = _held_from(sets, np.where(phase == ENDURANCE, levels, 0.0), held.amplitude)
    # tau: 0 while resting, else a step at the tempo of each frame's amplitude
    step = FRAME_S * tempos(amplitude)
    runs = np.flatnonzero(~idle_pair & np.append(True, idle_pair[:-1]))
    tau = np.zeros(count)
    moving = ~idle_pair
    if moving.any():
        origins = np.zeros(len(runs))
        if runs[0] == 0:
            origins[0] = held.tau
        tau[moving] = _running_sums(step[moving], _compressed(runs, moving), origins)
    end_tau = held.tau if skipped.all() else float(tau[-1])
    avoid_t, avoid_speed, end = _avoidance(held, phase, fired & ~skipped, levels, action)
    return Clocks(
        np.where(skipped, 0.0, amplitude),
        np.where(skipped, 0.0, tau),
        np.where(skipped, 0.0, avoid_t),
        np.where(skipped, 0.0, avoid_speed),
        weight,
        fades.tolist(),
        Held(
            int(phase[-1]),
            end_tau,
            float(amplitude[-1]),
            end[0],
            end[1],
            end[2],
            max(int(left[-1]) - 1, 0),
        ),
    )


def _fades(
    held: Held,
    at_rest: bool,
    phase: np.ndarray,
    prev: np.ndarray,
    fired: np.ndarray,
    fade_frames: int,
    first_may_rest: bool,
) -> np.ndarray:
    """The frames where a cross-fade starts: wherever an action fires or the phase
    changes, unless the frame is skipped at rest (a fire there plays nothing) or an
    endurance starts with the arm at rest. Whether the arm is at rest depends on the fades
    before, so the candidates are gone through in order."""
    starts: list[int] = []
    latest = -1
    for i in np.flatnonzero(fired | (phase != prev)).tolist():
        left = max(fade_frames - (i - latest), 0) if latest >= 0 else max(held.blend_left - i, 0)
        resting = int(prev[i]) == IDLE and not left
        if resting and phase[i] == IDLE and (i or first_may_rest):
            continue  # skipped: nothing changes at rest
        if phase[i] == ENDURANCE and (resting if i else at_rest):
            continue  # its loop starts at neutral, where the arm is
        starts.append(i)
        latest = i
    return np.array(starts, dtype=np.int64)


def _avoidance(
    held: Held,
    phase: np.ndarray,
    fires: np.ndarray,
    levels: np.ndarray,
    action: Callable[[int], Action],
) -> tuple[np.ndarray, np.ndarray, tuple[float, float, int]]:
    """The avoidance clock and speed at each frame, and (clock, rate, speed) after the
    last: from a fire, the clock starts at one step of its rate and adds one each frame
    of a one-shot; between, it holds."""
    at = np.flatnonzero(fires)
    fired = list(zip(phase[at].tolist(), levels[at].tolist(), strict=True))
    scales = [action(code).time_scale(level) for code, level in fired]
    speeds = [action(code).speed(level) for code, level in fired]
    touched = fires | (phase >= AVOIDANCE)
    where = np.flatnonzero(touched)
    count = len(phase)
    clock = np.full(count, held.avoid_t)
    if len(where):
        # one run per fire, and one before the first for a one-shot carried over
        run_of = np.cumsum(fires[where])  # 0: before the first fire
        carried = not fires[where[0]]
        rates = np.array([held.avoid_scale, *scales])
        step = FRAME_S * rates[run_of]
        runs = np.flatnonzero(np.diff(run_of, prepend=-1) != 0)
        origins = np.zeros(len(runs))
        if carried:
            origins[0] = held.avoid_t
        clock = _held_from(
            touched, _spread(where, _running_sums(step, runs, origins), count), held.avoid_t
        )
    speed = _held_from(
        fires, _spread(at, np.array(speeds, dtype=float), count), float(held.avoid_speed)
    )
    end = (
        float(clock[-1]),
        scales[-1] if scales else held.avoid_scale,
        speeds[-1] if speeds else held.avoid_speed,
    )
    return clock, speed, end


def _spread(at: np.ndarray, values: np.ndarray, count: int) -> np.ndarray:
    column = np.zeros(count)
    column[at] = values
    return column


def _held_from(sets: np.ndarray, values: np.ndarray, start: float) -> np.ndarray:
    """At each frame, ``values`` at the last frame up to it where ``sets``; ``start``
    before the first."""
    source = np.where(sets, np.arange(len(sets)), -1)
    source = np.maximum.accumulate(source)
    return np.where(source >= 0, values[np.maximum(source, 0)], start)


def _compressed(runs: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """Where each run (by its first frame's index) starts among the ``kept`` frames."""
    starts: np.ndarray = (np.cumsum(kept) - 1)[runs]
    return starts


def _running_sums(steps: np.ndarray, runs: np.ndarray, origins: np.ndarray) -> np.ndarray:
    """Within each run (``runs``: their first indices, ascending, the first 0), its origin
    plus its steps so far, added left to right as a loop adds them: bit for bit the
    loop's sums. Runs of similar length are summed together as the rows of one array
    (``cumsum`` along a row adds in order), so a block of short runs costs a few numpy
    calls, not one each."""
    count = len(steps)
    lengths = np.diff(runs, append=count)
    out = np.empty(count)
    band = np.floor(np.log2(lengths)).astype(np.int64)
    for b in np.unique(band).tolist():
        rows = np.flatnonzero(band == b)
        width = int(lengths[rows].max())
        cells = runs[rows, None] + np.arange(width)
        inside = cells < (runs[rows] + lengths[rows])[:, None]
        table = np.empty((len(rows), width + 1))
        table[:, 0] = origins[rows]
        table[:, 1:] = steps[np.minimum(cells, count - 1)]
        sums = np.cumsum(table, axis=1)[:, 1:]
        out[cells[inside]] = sums[inside]
    return out
