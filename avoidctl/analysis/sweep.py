"""Parameter sweeps: every combination of some profile values over one or more logs,
vectorized across combinations with numpy, agreeing exactly with replay.

Each combination is built the ordinary way (overrides applied to the profile, validated,
its Pipeline built), so its parameters are the very numbers replay would use. The
distances of a log depend only on the clamp, missing-reading and median settings, so
they are computed once per group of combinations sharing those with the model's own
step; n comes from the model's own function for each distinct curve; then s and the
phases advance for all combinations of the group at once, with the same floating-point
operations, in the same order, as the scalar step.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from avoidctl.analysis.distance_log import DistanceLog
from avoidctl.config.pipeline import Pipeline, Setup, with_overrides
from avoidctl.errors import InputError, Problem
from avoidctl.step.model import Params, State, advance, momentary_dislike
from avoidctl.step.names import Dominance, RelationshipName
from avoidctl.step.rate import FPS

MAX_COMBINATIONS = 1_000_000
METRICS = ("first_avoid_frame", "avoid_count", "mean_intensity", "endurance_share")


@dataclass(frozen=True)
class SweepParam:
    key: str
    texts: list[str]


def _text(value: float) -> str:
    return str(int(value)) if value.is_integer() else repr(value)


def parse_param(spec: str) -> SweepParam:
    """``KEY=START:STOP:STEP`` (STOP included when a step lands on it), ``KEY=A,B,C`` or
    ``KEY=VALUE``."""
    key, sep, values = spec.partition("=")
    key = key.strip()
    where = f"--param {spec}"
    if not sep or not key or not values.strip():
        raise InputError(Problem("expected KEY=START:STOP:STEP or KEY=A,B,C", field=where))
    try:
        if ":" in values:
            parts = [float(x) for x in values.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step_ = parts
        else:
            numbers = [float(x) for x in values.split(",")]
            if not all(math.isfinite(x) for x in numbers):
                raise ValueError
            return SweepParam(key, [_text(x) for x in numbers])
    except ValueError:
        raise InputError(
            Problem("values must be finite numbers: START:STOP:STEP or A,B,C", field=where)
        ) from None
    if not all(math.isfinite(x) for x in (start, stop, step_)) or step_ <= 0:
        raise InputError(Problem("STEP must be a positive finite number", field=where))
    if stop < start:
        raise InputError(Problem(f"STOP {stop:g} is below START {start:g}", field=where))
    count = math.floor((stop - start) / step_ + 1e-9) + 1
    if count > MAX_COMBINATIONS:
        raise InputError(Problem(f"{count} values is too many", field=where))
    return SweepParam(key, [_text(round(start + i * step_, 12)) for i in range(count)])


def combinations(params: Sequence[SweepParam]) -> list[tuple[str, ...]]:
    total = math.prod(len(p.texts) for p in params)
    if total > MAX_COMBINATIONS:
        raise InputError(f"{total} combinations is more than {MAX_COMBINATIONS}")
    return list(itertools.product(*(p.texts for p in params)))


def build_pipelines(
    setup: Setup,
    params: Sequence[SweepParam],
    relationship: RelationshipName,
    dominance: Dominance | None,
) -> tuple[list[tuple[str, ...]], list[Pipeline]]:
    combos = combinations(params)
    pipelines = []
    for combo in combos:
        overrides = [f"{p.key}={value}" for p, value in zip(params, combo, strict=True)]
        try:
            pipelines.append(
                Pipeline.build(with_overrides(setup, overrides), relationship, dominance)
            )
        except InputError as exc:
            raise InputError(
                [
                    Problem(f"the combination {' '.join(overrides)} is not a valid profile:"),
                    *exc.problems,
                ]
            ) from None
    return combos, pipelines


def avoidance_frames(
    speed_min: np.ndarray,
    speed_max: np.ndarray,
    speed_gain: np.ndarray,
    speed_cap: np.ndarray,
    total_s: np.ndarray,
    intensity: np.ndarray,
) -> np.ndarray:
    """animate.Avoidance.frames for arrays: the same operations in the same order
    (round half to even, like Python's round)."""
    raw = (speed_min + (speed_max - speed_min) * np.minimum(intensity, 1.0)) * speed_gain
    speed = np.maximum(1.0, np.minimum(np.rint(raw), speed_cap))
    seconds = total_s / (speed / speed_max)
    frames: np.ndarray = np.maximum(1.0, np.ceil(seconds * FPS - 1e-9))
    return frames


def _distances(p: Params, readings: Sequence[float | None]) -> list[float]:
    _, frames = advance(p, State(), readings)
    distances: list[float] = frames.distance_cm.tolist()
    return distances


def _group_key(p: Params) -> tuple[object, ...]:
    return (
        p.scale,
        p.offset_cm,
        p.min_cm,
        p.below_min_cm,
        p.max_cm,
        p.above_max_cm,
        p.hold_frames,
        p.missing_cm,
        p.median_window,
    )


Progress = Callable[[int], None]


def groups_of(pipelines: Sequence[Pipeline]) -> list[list[int]]:
    """Indices of the pipelines that share a distance sequence (clamp, missing, median)."""
    groups: dict[tuple[object, ...], list[int]] = {}
    for i, pipe in enumerate(pipelines):
        groups.setdefault(_group_key(pipe.params), []).append(i)
    return list(groups.values())


def simulate(
    pipelines: Sequence[Pipeline],
    readings: Sequence[float | None],
    progress: Progress | None = None,
) -> list[dict[str, Any]]:
    """The replay figures (Summary.stats, without times) of every pipeline over one log;
    ``progress(frames)`` is told of every 1000 frames stepped."""
    results: list[dict[str, Any]] = [{} for _ in pipelines]
    for members in groups_of(pipelines):
        group = [pipelines[i] for i in members]
        for i, stats in zip(members, _simulate_group(group, readings, progress), strict=True):
            results[i] = stats
    return results


def _simulate_group(
    pipelines: Sequence[Pipeline],
    readings: Sequence[float | None],
    progress: Progress | None,
) -> list[dict[str, Any]]:
    params = [pipe.params for pipe in pipelines]
    distances = _distances(params[0], readings)
    curves: dict[tuple[float, float, float], int] = {}
    curve_of = np.array(
        [curves.setdefault((p.a, p.b, p.personal_space_cm), len(curves)) for p in params]
    )
    unique = sorted(set(distances))
    index_of = {d: i for i, d in enumerate(unique)}
    table = np.empty((len(unique), len(curves)))
    probe = {k: params[int(np.argmax(curve_of == v))] for k, v in curves.items()}
    for curve, column in curves.items():
        for d, row in index_of.items():
            table[row, column] = momentary_dislike(d, probe[curve])
    rows = np.array([index_of[d] for d in distances], dtype=np.intp)

    count = len(params)
    decay = np.array([p.decay for p in params])
    tolerance = np.array([p.tolerance for p in params])
    max_dislike = np.array([p.max_dislike for p in params])
    idle_floor = np.array([p.idle_floor for p in params])
    av = [pipe.animator.avoidance for pipe in pipelines]
    speed_min = np.array([a.speed_min for a in av], dtype=float)
    speed_max = np.array([a.speed_max for a in av], dtype=float)
    speed_gain = np.array([a.speed_gain for a in av])
    speed_cap = np.array([a.speed_cap for a in av], dtype=float)
    total_s = np.array([a.curve.end_s + a.return_s for a in av])

    s = np.zeros(count)
    until = np.zeros(count)
    first = np.zeros(count, dtype=np.int64)
    avoid_count = np.zeros(count, dtype=np.int64)
    intensity_sum = np.zeros(count)
    endurance = np.zeros(count, dtype=np.int64)
    single_curve = len(curves) == 1
    for t, row in enumerate(rows, start=1):
        n = table[row, 0] if single_curve else table[row][curve_of]
        s = n + decay * s
        free = until <= t
        fire = free & (s > tolerance)
        if fire.any():
            idx = np.flatnonzero(fire)
            intensity = np.minimum(s[idx] / max_dislike[idx], 1.0)
            until[idx] = t + avoidance_frames(
                speed_min[idx],
                speed_max[idx],
                speed_gain[idx],
                speed_cap[idx],
                total_s[idx],
                intensity,
            )
            intensity_sum[idx] += intensity
            avoid_count[idx] += 1
            first[idx[first[idx] == 0]] = t
        endurance += free & ~fire & (s > idle_floor)
        if progress is not None and t % 1000 == 0:
            progress(1000)
    if progress is not None:
        progress(len(rows) % 1000)
    frames = max(len(rows), 1)
    return [
        {
            "first_avoid_frame": int(first[i]) if first[i] else None,
            "avoid_count": int(avoid_count[i]),
            "mean_intensity": float(intensity_sum[i]) / int(avoid_count[i])
            if avoid_count[i]
            else None,
            "endurance_share": int(endurance[i]) / frames,
        }
        for i in range(count)
    ]


def run_sweep(
    setup: Setup,
    params: Sequence[SweepParam],
    relationship: RelationshipName,
    dominance: Dominance | None,
    logs: Sequence[DistanceLog],
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """One row per combination and log: the parameter values, then the figures.
    ``progress(done, total)`` counts frames stepped across all groups and logs."""
    combos, pipelines = build_pipelines(setup, params, relationship, dominance)
    total = len(groups_of(pipelines)) * sum(len(log.readings) for log in logs)
    done = 0

    def advance(frames: int) -> None:
        nonlocal done
        done += frames
        if progress is not None:
            progress(done, total)

    rows = []
    for log in logs:
        for combo, stats in zip(combos, simulate(pipelines, log.readings, advance), strict=True):
            rows.append(
                {
                    **{p.key: v for p, v in zip(params, combo, strict=True)},
                    "log": str(log.path),
                    **stats,
                }
            )
    return rows
