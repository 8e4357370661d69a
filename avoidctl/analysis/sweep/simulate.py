"""Parameter sweeps: every combination of a grid over one or more logs, vectorized across
combinations with numpy, agreeing exactly with replay, in bounded memory.

A log is read block by block, once. The distances of a block and their approach speeds
depend only on the clamp, missing-reading and median settings and the speed cap, so
they are computed once per group of combinations sharing those, with the model's own
step; n comes from the model's own function for each distinct curve, times each
combination's approach factor. Without a discharge, the walk (``walk``) computes s once
for each series of combinations sharing it and visits only the frames where an avoidance
fires; with one, s (discharged where an avoidance fires) and the phases advance a frame
at a time for a chunk of the group's combinations at once. Both use the same
floating-point operations, in the same order, as the scalar step. Chunks are sized so
that the work stays within a memory budget, however many combinations and however long
the logs.

For a fit, ``first_avoidances`` also records, for each combination, how far into its
first avoidance's frame s crossed the threshold (``crossing_fraction``), from s just
before and at that frame: what a fit needs to place the crossing between frames.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from avoidctl.analysis.sweep.budget import (
    CHUNK_BYTES,
    DEFAULT_BUDGET_MB,
    RESERVE_BYTES,
    budgeted,
    held_bytes,
)
from avoidctl.analysis.sweep.figures import Figures, Lookup, avoidance_frames, crossing_fraction
from avoidctl.analysis.sweep.grid import Grid, combinations
from avoidctl.analysis.sweep.walk import refire_walk
from avoidctl.analysis.sweep.workers import Workers
from avoidctl.config.input_files import check_input
from avoidctl.records.distance_log import Block, DistanceLog
from avoidctl.step.model import State, advance, momentary_dislike

# groups of sensing settings stepped together over a log (each holds its Params and
# State, some 2 KB, within RESERVE_BYTES): a sweep whose every combination senses
# differently reads its log once for each GROUP_BATCH of them
GROUP_BATCH = 1024
# about how long a piece takes (whether a pool is worth starting): reading and sensing a
# log's frames, for each piece; each combination-frame of the walk; and a log row's bytes
PART_FRAME_S, COMBINATION_FRAME_S, BYTES_PER_ROW = 6e-6, 4e-9, 12
PART_S = 4e-3  # and a piece of a log however short (a fit's 4,096 points over 15 frames)
# A worker's task is several short logs (a fit's trials), its figures at most TASK_BYTES
# (few are in flight: AHEAD a worker), and at least TASKS_A_WORKER tasks each: a task
# costs the pool about 2 ms, as much as a 15-frame log's sweep
TASK_BYTES, TASKS_A_WORKER = 1 << 20, 4
DEALT = 4  # series (or blocks) of the grid dealt to each piece of it, at least (``_pieces``)

Progress = Callable[[int], None]


def estimated_frames(path: Path) -> int:
    """About how many rows a log has (its lines, counted in its bytes): for a progress
    bar's total only, so a quoted or blank line counted wrong does no harm."""
    lines = 0
    check_input(path, "log")
    with path.open("rb") as handle:
        while chunk := handle.read(1 << 20):
            lines += chunk.count(b"\n")
    return max(lines - 1, 1)


def _chunks(curves: np.ndarray, distances: int, budget_bytes: float) -> Iterator[slice]:
    """Slices of a group's combinations (sorted by curve) whose table of n (one column per
    distinct curve, one row per distinct distance) and work fit ``budget_bytes``;
    at least one combination each."""
    new_curve = np.ones(len(curves), dtype=np.int64)
    new_curve[1:] = curves[1:] != curves[:-1]
    seen = np.cumsum(new_curve)  # distinct curves among the first j + 1
    table, each = 8.0 * distances, float(CHUNK_BYTES)
    # the chunk start..j costs table * (seen[j] - seen[start] + 1) + each * (j - start + 1);
    # cost(j) = table * seen[j] + each * j rises with j, so its bound is found by bisection
    cost = table * seen + each * np.arange(len(curves))
    start = 0
    while start < len(curves):
        limit = budget_bytes + table * (seen[start] - 1) + each * (start - 1)
        end = int(np.searchsorted(cost, limit, side="right"))
        stop = max(start + 1, end)
        yield slice(start, stop)
        start = stop


def _simulate(
    grid: Grid, log: Blocks, budget: float, progress: Progress | None, crossing: bool = False
) -> tuple[Figures, int]:
    """Every combination over one log, its chunks' work within ``budget`` bytes;
    (figures, frames)."""
    figures = Figures(grid.count, crossing)
    order = np.lexsort((grid.curve, grid.group))
    starts = np.flatnonzero(np.diff(grid.group[order], prepend=-1))
    bounds = [*starts.tolist(), grid.count]
    done = 0
    for at in range(0, len(starts), GROUP_BATCH):
        batch = [order[a:b] for a, b in itertools.pairwise(bounds[at : at + GROUP_BATCH + 1])]
        done = _simulate_groups(grid, log, batch, figures, budget, progress)
    return figures, done


def _simulate_groups(
    grid: Grid,
    log: Blocks,
    members: list[np.ndarray],
    figures: Figures,
    budget: float,
    progress: Progress | None,
) -> int:
    """The combinations of some groups (``members``: each group's, sorted by curve) over
    the whole log, a block at a time; the frames stepped."""
    cols = grid.columns
    params = [grid.group_of(int(grid.group[group[0]])) for group in members]
    states = [State() for _ in members]
    done = 0
    for block in log.blocks():
        for k, group in enumerate(members):
            states[k], frames = advance(params[k], states[k], block.readings)
            unique, rows = np.unique(frames.distance_cm, return_inverse=True)
            for part in _chunks(grid.curve[group], len(unique), budget):
                idx = group[part]
                curves, local = np.unique(grid.curve[idx], return_inverse=True)
                table = np.empty((len(unique), len(curves)))
                for column, c in enumerate(curves.tolist()):
                    p = grid.curve_of(c)
                    table[:, column] = [momentary_dislike(d, p) for d in unique.tolist()]
                n_of = table[:, 0] if len(curves) == 1 else None
                lookup = Lookup(rows, table, n_of, local, frames.approach_cm_s)
                room = budget - table.nbytes - CHUNK_BYTES * len(idx)
                refire = "discharge" not in cols or bool((cols["discharge"][idx] == 1.0).all())
                if not (refire and refire_walk(figures, cols, idx, lookup, done, progress, room)):
                    _step(figures, cols, idx, lookup, done, progress)  # a discharge: every frame
                del table, n_of, lookup  # before the next chunk's: one table at a time
        done += len(block.readings)
    return done


def _step(
    figures: Figures,
    cols: dict[str, np.ndarray],
    idx: np.ndarray,
    lookup: Lookup,
    done: int,
    progress: Progress | None,
) -> None:
    """The frames of one block for the combinations ``idx``: n, s, the avoidance windows
    and the figures, carried on from the block before."""
    table, n_of, local = lookup.table, lookup.n_of, lookup.local
    gain = ref = np.ones(0)
    speeds: list[float] | None = None  # the approach factor: only when a k is not 0
    if "approach_gain" in cols and cols["approach_gain"][idx].any():
        gain, ref = cols["approach_gain"][idx], cols["approach_ref_cm_s"][idx]
        speeds = lookup.speeds.tolist()
    discharge = cols["discharge"][idx] if "discharge" in cols else None
    decay, tolerance = cols["decay"][idx], cols["tolerance"][idx]
    max_dislike, idle_floor = cols["max_dislike"][idx], cols["idle_floor"][idx]
    speed_min, speed_max = cols["speed_min"][idx], cols["speed_max"][idx]
    speed_gain, speed_cap = cols["speed_gain"][idx], cols["speed_cap"][idx]
    total_s = cols["total_s"][idx]
    s, until = figures.s[idx], figures.until[idx]
    first, avoid_count = figures.first[idx], figures.avoid_count[idx]
    intensity_sum, endurance = figures.intensity_sum[idx], figures.endurance[idx]
    fraction = None if figures.fraction is None else figures.fraction[idx]
    for t, row in enumerate(lookup.rows.tolist(), start=done + 1):
        n = n_of[row] if n_of is not None else table[row][local]
        if speeds is not None:  # as the model: n * (1 + k * v / v_ref)
            n = n * (1.0 + gain * speeds[t - done - 1] / ref)
        if fraction is not None:
            before = s
        s = n + decay * s
        free = until <= t
        fire = free & (s > tolerance)
        if np.count_nonzero(fire):  # as fire.any(), without its Python-level wrapper
            at = np.flatnonzero(fire)
            if fraction is not None:  # before a discharge changes s
                new = at[first[at] == 0]
                fraction[new] = crossing_fraction(before[new], s[new], tolerance[new])
            intensity = np.minimum(s[at] / max_dislike[at], 1.0)
            until[at] = t + avoidance_frames(
                speed_min[at], speed_max[at], speed_gain[at], speed_cap[at], total_s[at], intensity
            )
            if discharge is not None:  # 1 for refire: s as it was
                s[at] = s[at] * discharge[at]
            intensity_sum[at] += intensity
            avoid_count[at] += 1
            first[at[first[at] == 0]] = t
            endurance += free & ~fire & (s > idle_floor)
        else:  # most frames: with nothing fired, free & ~fire is free (two steps fewer)
            endurance += free & (s > idle_floor)
        if progress is not None and (t - done) % 1000 == 0:
            progress(1000 * len(idx))
    if progress is not None:
        progress(len(lookup.rows) % 1000 * len(idx))
    figures.s[idx], figures.until[idx] = s, until
    figures.first[idx], figures.avoid_count[idx] = first, avoid_count
    figures.intensity_sum[idx], figures.endurance[idx] = intensity_sum, endurance
    if fraction is not None:
        figures.fraction[idx] = fraction  # type: ignore[index]


class Blocks(Protocol):
    """A log as the sweep reads it: its path (for the rows) and its blocks, in order."""

    @property
    def path(self) -> Path: ...

    def blocks(self) -> Iterator[Block]: ...


@dataclass(frozen=True)
class ShippedLog:
    """A log's blocks read here, for workers that cannot read its file (a cluster's)."""

    path: Path
    read: list[Block]

    def blocks(self) -> Iterator[Block]:
        return iter(self.read)


@dataclass(frozen=True)
class _Shared:
    """What each worker gets once: the grid, the logs and each chunk's work budget."""

    grid: Grid
    logs: Sequence[Blocks]
    budget: float
    crossing: bool = False


def _sweep_part(
    shared: _Shared, item: tuple[range, slice | np.ndarray], report: Progress
) -> list[tuple[Figures, int]]:
    """The combinations of one piece of the grid over some logs (a worker's task)."""
    logs, part = item
    grid, budget = shared.grid.part(part), shared.budget
    return [_simulate(grid, shared.logs[j], budget, report, shared.crossing) for j in logs]


def run_sweep(
    grid: Grid,
    logs: Sequence[DistanceLog],
    budget_mb: float = DEFAULT_BUDGET_MB,
    progress: Progress | None = None,
    workers: Workers | None = None,
) -> Iterator[dict[str, Any]]:
    """One row per combination and log, log by log: the parameter values, then the
    figures. ``progress(n)`` is told of every n frames stepped for a combination. With
    ``workers``, each log's combinations are cut into as many pieces as make one for
    each worker (``_pieces``), and the pieces x logs are stepped at once; the budget is
    shared among the workers (``held_bytes``, then the chunks' work divided among them)."""
    keys = [p.key for p in grid.params]
    for log, (figures, stepped) in zip(
        logs, _stepped(grid, logs, budget_mb, progress, workers), strict=True
    ):
        where = str(log.path)
        for combo, stats in zip(combinations(grid.params), figures.stats(stepped), strict=True):
            yield {**dict(zip(keys, combo, strict=True)), "log": where, **stats}


def first_avoidances(
    grid: Grid,
    logs: Sequence[DistanceLog],
    budget_mb: float = DEFAULT_BUDGET_MB,
    progress: Progress | None = None,
    workers: Workers | None = None,
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """For each log, as ``run_sweep`` steps it: each combination's first avoidance frame
    (0: none) and its ``crossing_fraction`` there; arrays, not rows (a fit reads
    thousands of logs, and building a row per combination took it most of its time)."""
    for figures, _ in _stepped(grid, logs, budget_mb, progress, workers, crossing=True):
        assert figures.fraction is not None
        yield figures.first, figures.fraction


def _stepped(
    grid: Grid,
    logs: Sequence[DistanceLog],
    budget_mb: float,
    progress: Progress | None,
    workers: Workers | None,
    crossing: bool = False,
) -> Iterator[tuple[Figures, int]]:
    """Each log's figures and the frames stepped, from its pieces' (each worker's)."""
    each = grid.bytes_per_combination
    workers = budgeted(workers or Workers(), grid.count, budget_mb, each)
    frames = sum(log.path.stat().st_size / BYTES_PER_ROW for log in logs)
    slices = min(-(-workers.count // len(logs)) if logs else 1, grid.count)
    seconds = frames * (slices * PART_FRAME_S + grid.count * COMBINATION_FRAME_S)
    seconds += slices * len(logs) * PART_S
    if not workers.spreads(seconds, slices * len(logs)):  # here, each log whole
        workers, slices = Workers(), 1
    held = held_bytes(grid.count, each, workers.count) + RESERVE_BYTES
    work = (budget_mb * 2**20 - held) / workers.count
    parts = _pieces(grid, slices)
    shipped: Sequence[Blocks] = (
        logs if workers.same_files else [ShippedLog(log.path, list(log.blocks())) for log in logs]
    )
    a_task = 1 if len(parts) > 1 else _logs_a_task(grid.count, len(logs), workers.count)
    items = [
        (range(j, min(j + a_task, len(logs))), part)
        for j in range(0, len(logs), a_task)
        for part in parts
    ]
    shared = _Shared(grid, shipped, max(work, 0.0), crossing)
    results = itertools.chain.from_iterable(
        workers.map(_sweep_part, shared, items, progress, seconds)
    )
    for _ in logs:
        done = [next(results) for _ in parts]
        if len(done) == 1:
            yield done[0]
            continue
        whole = Figures(grid.count, crossing)
        for part, (figures, _) in zip(parts, done, strict=True):
            whole.fill(part, figures)
        yield whole, done[0][1]


def _logs_a_task(count: int, logs: int, workers: int) -> int:
    """How many logs a task sweeps (``count`` combinations each): one here; on workers,
    as many as TASK_BYTES of figures hold, leaving each worker TASKS_A_WORKER tasks."""
    if workers == 1:
        return 1
    held = TASK_BYTES // (count * Figures.BYTES_PER_COMBINATION)
    return max(1, min(held, logs // (workers * TASKS_A_WORKER)))


def _pieces(grid: Grid, pieces: int) -> list[slice | np.ndarray]:
    """The combinations cut into ``pieces`` of about as many each (each piece in the
    grid's order), from the combinations sorted by what their s depends on (sensing,
    curve, decay, approach factor): the walk computes s once a series of them.

    The series are dealt whole, there and back (0, 1, 1, 0, 0, 1, ...), so that each
    piece has as much of every part of the grid: the walk's work grows with s (a higher
    decay fires more often), and a piece of the low decays beside one of the high was
    half the other's work (0.7 and 1.4 s of a 100 x 100 sweep over an hour). With fewer
    than DEALT series a piece, the sorted order is cut into DEALT blocks a piece, dealt
    so (a series cut through is computed in each piece that has some of it)."""
    if pieces == 1:
        return [slice(0, grid.count)]
    cols = grid.columns
    keys = [cols[k] for k in ("approach_ref_cm_s", "approach_gain") if k in cols]
    order = np.lexsort((*keys, cols["decay"], grid.curve, grid.group))
    new = np.zeros(grid.count, dtype=bool)
    for key in (grid.group, grid.curve, cols["decay"], *keys):
        ranked = key[order]
        new[1:] |= ranked[1:] != ranked[:-1]
    dealt = np.cumsum(new)  # each combination's series, in that order
    if dealt[-1] + 1 < pieces * DEALT:
        blocks = min(pieces * DEALT, grid.count)
        dealt = np.arange(grid.count) * blocks // grid.count
    turn, k = np.divmod(dealt, pieces)
    piece = np.where(turn % 2 == 0, k, pieces - 1 - k)
    return [np.sort(order[piece == j]) for j in range(pieces)]
