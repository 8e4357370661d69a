"""The paper's internal state, one 10 fps frame at a time (the Step).

    calibration -> median -> clamp -> v_t -> n_t = a*exp(b*d_t)*(1 + k*v_t/v_ref)
        -> s_t = n_t + c*s_{t-1} -> phase (and, after an avoidance, s_t * discharge)

With the defaults, k = 0 (no ``approach_gain``) and a discharge of 1 (``after_avoidance:
refire``), every frame is the paper's model's.

``advance`` is pure: the parameters, the previous state and the readings (None for a
missing one) give the next state and the frames' records. No clock, no I/O, no
randomness, so the live run (one frame at a time) and a replay of its log (a block at a
time) compute the very same frames.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from itertools import accumulate

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from avoidctl.step.rate import FPS


class Phase(StrEnum):
    idle = "idle"
    endurance = "endurance"
    avoidance = "avoidance"


AVOID_EVENT = "avoid"


@dataclass(frozen=True, slots=True)
class Params:
    """What the step needs, resolved once from a profile, relationship and Dominance.

    ``avoidance_frames(intensity)``: how long the avoidance motion plays at it; ``scale``
    and ``offset_cm``: the sensor calibration applied to every raw reading before the clamp.
    ``approach_*``: k, v_ref and the cap on v in n's approach term; ``discharge``: what s
    is multiplied by on the frame an avoidance fires (1: kept, the ``refire`` reading).
    """

    a: float
    b: float
    decay: float
    personal_space_cm: float
    tolerance: float
    max_dislike: float
    idle_floor: float
    min_cm: float
    below_min_cm: float
    max_cm: float
    above_max_cm: float
    hold_frames: int
    missing_cm: float
    median_window: int
    avoidance_frames: Callable[[float], int]
    endurance_motion: str
    avoidance_motion: str
    scale: float = 1.0
    offset_cm: float = 0.0
    approach_gain: float = 0.0
    approach_ref_cm_s: float = 100.0
    approach_max_cm_s: float = 300.0
    discharge: float = 1.0


@dataclass(frozen=True, slots=True)
class State:
    """Everything carried from one frame to the next. ``held_cm`` is also the distance of
    the last frame with a reading and ``missing_run`` the frames without one since: what
    the next reading's approach speed is measured from."""

    frame: int = 0
    s: float = 0.0
    held_cm: float | None = None
    missing_run: int = 0
    recent_raw: tuple[float, ...] = ()
    avoid_until: int = 0
    avoid_intensity: float = 0.0


@dataclass(frozen=True, slots=True)
class Frame:
    """One frame's record: what the robot sensed, felt and expressed."""

    frame: int
    distance_raw_cm: float | None
    distance_cm: float
    n: float
    s: float
    phase: Phase
    motion: str
    intensity: float
    event: str
    approach_cm_s: float = 0.0


def clamp(measured_cm: np.ndarray, p: Params) -> np.ndarray:
    """The paper's clamp: below the sensor's near limit is touching, above its far limit nobody."""
    clamped: np.ndarray = np.where(
        measured_cm < p.min_cm,
        p.below_min_cm,
        np.where(measured_cm > p.max_cm, p.above_max_cm, measured_cm),
    )
    return clamped


def momentary_dislike(distance_cm: float, p: Params) -> float:
    """n_t = a*exp(b*d_t) inside the personal space, 0 outside it."""
    if distance_cm >= p.personal_space_cm:
        return 0.0
    return p.a * math.exp(p.b * distance_cm)


@dataclass(frozen=True, slots=True)
class Frames:
    """Consecutive frames column by column: what ``advance`` computes for a block of
    readings. Frame ``i`` of the block is frame number ``first + i``."""

    first: int
    distance_raw_cm: np.ndarray  # NaN where the reading is missing
    distance_cm: np.ndarray
    n: np.ndarray
    s: np.ndarray
    phase: np.ndarray  # PHASES codes
    intensity: np.ndarray
    fired: np.ndarray  # bool: an avoidance fires at this frame
    endurance_motion: str
    avoidance_motion: str
    approach_cm_s: np.ndarray  # v_t, the approach speed n was computed with

    @classmethod
    def of(cls, frames: Sequence[Frame]) -> Frames:
        """Frames made one by one (previews and tests) as a block."""
        motions = {f.phase: f.motion for f in frames}
        return cls(
            frames[0].frame if frames else 1,
            np.array([f.distance_raw_cm for f in frames], dtype=float),
            np.array([f.distance_cm for f in frames]),
            np.array([f.n for f in frames]),
            np.array([f.s for f in frames]),
            np.array([PHASES.index(f.phase) for f in frames], dtype=np.int8),
            np.array([f.intensity for f in frames]),
            np.array([f.event == AVOID_EVENT for f in frames], dtype=bool),
            motions.get(Phase.endurance, ""),
            motions.get(Phase.avoidance, ""),
            np.array([f.approach_cm_s for f in frames]),
        )

    def __len__(self) -> int:
        return len(self.distance_raw_cm)

    def motion(self, code: int) -> str:
        return (
            self.avoidance_motion
            if code == AVOIDANCE
            else self.endurance_motion
            if code == ENDURANCE
            else ""
        )

    def frame(self, i: int) -> Frame:
        code = int(self.phase[i])
        raw = float(self.distance_raw_cm[i])
        return Frame(
            self.first + i,
            None if math.isnan(raw) else raw,
            float(self.distance_cm[i]),
            float(self.n[i]),
            float(self.s[i]),
            PHASES[code],
            self.motion(code),
            float(self.intensity[i]),
            AVOID_EVENT if self.fired[i] else "",
            float(self.approach_cm_s[i]),
        )


PHASES = (Phase.idle, Phase.endurance, Phase.avoidance)
IDLE, ENDURANCE, AVOIDANCE = range(3)


def advance(p: Params, state: State, readings: Sequence[float | None]) -> tuple[State, Frames]:
    """Advance one frame per reading: the one implementation of the step, for a live
    frame (a block of one) and a whole log alike, so both compute the very same numbers.

    Each stage is elementwise where the paper's equations are (calibration, clamp, v, n)
    and a loop only where a frame depends on the one before (s, the avoidance windows); n
    comes from ``math.exp`` for every distinct distance (times the approach factor, an
    elementwise product), so no vector library's rounding differs between a block of one
    and a block of a million."""
    count = len(readings)
    raw = np.array(readings, dtype=float)  # None -> NaN; readings themselves are finite
    present = ~np.isnan(raw)
    measured = p.scale * raw[present] + p.offset_cm
    recent = state.recent_raw
    if p.median_window > 1:
        measured, recent = _medians(measured, recent, p.median_window)
    distance, held, missing_run = _with_missing(p, state, present, clamp(measured, p))
    speed = approach_speeds(p, state, present, distance)
    n = _dislike(p, distance)
    if p.approach_gain:
        n = n * (1.0 + p.approach_gain * speed / p.approach_ref_cm_s)
    s, fires = _refired(p, state, n) if p.discharge == 1.0 else _discharged(p, state, n)
    phase, intensity, fired, avoid_until, avoid_intensity = _phases(p, state, s, fires)
    if count and phase[-1] != AVOIDANCE:
        avoid_until, avoid_intensity = 0, 0.0
    next_state = State(
        state.frame + count,
        float(s[-1]) if count else state.s,
        held,
        missing_run,
        recent,
        avoid_until,
        avoid_intensity,
    )
    frames = Frames(
        state.frame + 1,
        raw,
        distance,
        n,
        s,
        phase,
        intensity,
        fired,
        p.endurance_motion,
        p.avoidance_motion,
        speed,
    )
    return next_state, frames


def approach_speeds(
    p: Params, state: State, present: np.ndarray, distance: np.ndarray
) -> np.ndarray:
    """v_t in cm/s: how fast the (filtered) distance fell since the frame before with a
    reading, FPS * max(d_before - d_t, 0) / (frames between them), at most
    ``approach_max_cm_s``. Receding or still is 0; so is a frame without a reading
    (nothing was measured: n uses the held distance) and the first reading of all (no
    distance before it). A reading after missing ones is measured from the last reading
    before them, over the time since it."""
    every = bool(present.all())  # as a live frame is: no division but the first one's
    at = np.flatnonzero(present)
    now = distance if every else distance[at]
    if not len(now):
        return np.zeros(len(present))
    before = np.empty(len(now))
    before[0], before[1:] = now[0] if state.held_cm is None else state.held_cm, now[:-1]
    fell = np.minimum(np.maximum(before - now, 0.0), 1e300) * FPS  # 1e300: never overflows
    fell[0] /= state.missing_run + int(at[0]) + 1  # over the frames since the one before
    if not every:
        fell[1:] /= np.diff(at)
    speed = np.zeros(len(present))
    speed[at] = np.minimum(fell, p.approach_max_cm_s)
    return speed


def _medians(
    measured: np.ndarray, recent: tuple[float, ...], window: int
) -> tuple[np.ndarray, tuple[float, ...]]:
    """The median of each reading with the ones before it (up to ``window``), as
    ``statistics.median`` gives it: the middle one, or the mean of the middle two."""
    history = np.concatenate([np.array(recent, dtype=float), measured])
    before = len(recent)
    out = np.empty(len(measured))
    for k in range(min(len(measured), max(window - 1 - before, 0))):  # short windows
        out[k] = _middle(np.sort(history[: before + k + 1]))
    full = max(window - 1 - before, 0)
    if full < len(measured):
        start = before + full - window + 1
        rows = np.sort(sliding_window_view(history[start:], window), axis=1)
        out[full:] = _middle(rows)
    return out, tuple(history[-window:].tolist())


def _middle(rows: np.ndarray) -> np.ndarray:
    size = rows.shape[-1]
    middle: np.ndarray = (
        rows[..., size // 2] if size % 2 else (rows[..., size // 2 - 1] + rows[..., size // 2]) / 2
    )
    return middle


def _with_missing(
    p: Params, state: State, present: np.ndarray, sensed: np.ndarray
) -> tuple[np.ndarray, float | None, int]:
    """Distances for every frame: a missing reading holds the last distance for
    ``hold_frames``, then reads as ``missing_cm``; and the held distance and missing run
    to carry on."""
    count = len(present)
    distance = np.empty(count)
    distance[present] = sensed
    if not count:
        return distance, state.held_cm, state.missing_run
    if present.all():
        return distance, float(sensed[-1]), 0
    index = np.arange(count)
    last = np.maximum.accumulate(np.where(present, index, -1))
    missing = ~present
    run = np.where(last >= 0, index - last, state.missing_run + index + 1)
    inside = last >= 0
    held_value = np.where(
        inside, distance[np.maximum(last, 0)], np.nan if state.held_cm is None else state.held_cm
    )
    holding = missing & (run <= p.hold_frames) & ~np.isnan(held_value)
    distance[missing] = p.missing_cm
    distance[holding] = held_value[holding]
    held = float(distance[last[-1]]) if last[-1] >= 0 else state.held_cm
    return distance, held, int(run[-1]) if missing[-1] else 0


def _dislike(p: Params, distance: np.ndarray) -> np.ndarray:
    if not len(distance):
        return np.empty(0)
    unique, where = np.unique(distance, return_inverse=True)
    table = np.array([momentary_dislike(d, p) for d in unique.tolist()])
    result: np.ndarray = table[where.reshape(-1)]
    return result


Fire = tuple[int, float, int]  # an avoidance: index in the block, intensity, end frame


def _refired(p: Params, state: State, n: np.ndarray) -> tuple[np.ndarray, list[Fire]]:
    """s, and the avoidances: one fires when s exceeds e_th and none is playing; when it
    ends another fires if s is still above e_th, else the next crossing fires."""
    decay = p.decay
    s = np.array(list(accumulate(n.tolist(), lambda s, x: x + decay * s, initial=state.s))[1:])
    first = state.frame + 1  # frame number of s[0]
    until = state.avoid_until
    fires = []
    for i in np.flatnonzero(s > p.tolerance).tolist():
        if first + i < until:
            continue
        level = min(float(s[i]) / p.max_dislike, 1.0)
        until = first + i + p.avoidance_frames(level)
        fires.append((i, level, until))
    return s, fires


DISCHARGE_LOOKAHEAD = 64  # frames of s computed ahead at first, while none fires


def _discharged(p: Params, state: State, n: np.ndarray) -> tuple[np.ndarray, list[Fire]]:
    """s and the avoidances when s is multiplied by ``discharge`` on each frame one fires
    (at the intensity of s before it): fires as ``_refired`` finds them, s after each
    computed again from the discharged value, a stretch at a time (none can fire before
    the playing one ends), so a block costs about one pass however many fire."""
    values, decay, tolerance = n.tolist(), p.decay, p.tolerance
    count, first = len(values), state.frame + 1
    s = np.empty(count)
    fires: list[Fire] = []
    until, carry, at, ahead = state.avoid_until, state.s, 0, DISCHARGE_LOOKAHEAD
    while at < count:
        free = max(until - first, at)  # no fire before it
        end = min(count, free + ahead)
        part = list(accumulate(values[at:end], lambda s, x: x + decay * s, initial=carry))[1:]
        s[at:end] = part
        over = np.flatnonzero(s[free:end] > tolerance)
        if not len(over):
            at, carry, ahead = end, part[-1], ahead * 2
            continue
        i = free + int(over[0])
        level = min(float(s[i]) / p.max_dislike, 1.0)
        s[i] = s[i] * p.discharge
        until = first + i + p.avoidance_frames(level)
        fires.append((i, level, until))
        at, carry, ahead = i + 1, float(s[i]), DISCHARGE_LOOKAHEAD
    return s, fires


def _phases(
    p: Params, state: State, s: np.ndarray, fires: list[Fire]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, float]:
    """Every frame's phase and intensity: each avoidance plays for its whole length at the
    intensity it fired with; else endurance (s/e_th) above the idle floor, else idle."""
    count = len(s)
    enduring = s > p.idle_floor
    phase = np.where(enduring, ENDURANCE, IDLE).astype(np.int8)
    intensity = np.where(enduring, s / p.tolerance, 0.0)
    fired = np.zeros(count, dtype=bool)
    first = state.frame + 1  # frame number of s[0]
    until, level = state.avoid_until, state.avoid_intensity
    if until > first:  # an avoidance from before this block is still playing
        end = min(until - first, count)
        phase[:end], intensity[:end] = AVOIDANCE, level
    for i, level, until in fires:
        end = min(until - first, count)
        phase[i:end], intensity[i:end] = AVOIDANCE, level
        fired[i] = True
    return phase, intensity, fired, until, level
