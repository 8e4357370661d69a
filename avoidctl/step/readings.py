"""The per-reading stages of the step, before any frame depends on the one before it
reads: the median of the raw readings, a missing reading held or read as nobody there,
the approach speed, and n for each distinct distance."""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from avoidctl.step.params import Params, State
from avoidctl.step.rate import FPS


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


def approach_speeds(
    p: Params, state: State, present: np.ndarray, distance: np.ndarray
) -> np.ndarray:
    """v_t in cm/s: how fast the (filtered) distance fell since the frame before with a
    reading, FPS * max(d_before - d_t, 0) / (frames between them). Receding or still is
    0; so is a frame without a reading (nothing was measured: n uses the held distance)
    and the first reading of all (no distance before it). A reading after missing ones
    is measured from the last reading before them, over the time since it.

    What is the sensor's, not a hand's, is 0 too: a fall faster than
    ``approach_max_cm_s`` (back from a ~3300 cm spike, read as nobody at 700 cm, to a
    hand at 15 cm is 6850 cm/s) and a fall onto a reading below the sensor's near limit
    (a 0 cm glitch)."""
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
    speed[at] = np.where((fell > p.approach_max_cm_s) | (now < p.min_cm), 0.0, fell)
    return speed


def medians(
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


def with_missing(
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


def dislike(p: Params, distance: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """n of each frame: a·exp(b·d) of its distance (``momentary_dislike``, once for each
    distinct distance), times the approach factor 1 + k·v/v_ref of its approach speed
    when k is not 0."""
    if not len(distance):
        return np.empty(0)
    unique, where = np.unique(distance, return_inverse=True)
    table = np.array([momentary_dislike(d, p) for d in unique.tolist()])
    result: np.ndarray = table[where.reshape(-1)]
    if p.approach_gain:
        result = result * (1.0 + p.approach_gain * speed / p.approach_ref_cm_s)
    return result
