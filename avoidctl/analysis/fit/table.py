"""The model's first avoidance for the trials: at every point of a grid (the sweep,
vectorized) or at one point (the model's step over each log, ``fit.replayer``), and the
loss it scores.

Both find the very frame ``replay --set ... --json`` reports as ``first_avoid_frame``,
and place the crossing inside it: with s_{k-1} <= e_th < s_k at that frame k, the
predicted time is

    t = t_{k-1} + (e_th - s_{k-1}) / (s_k - s_{k-1}) * (t_k - t_{k-1})

on the log's own clock (its ``time_s``, else frame x 0.1 s; the frame before the first
is 0.1 s before it, with s_0 = 0). So the time moves smoothly with the constants, not
in whole frames, and meets itself where the crossing moves from one frame to the next:
a loss a local search can follow. The replayed frames themselves are unchanged. The
loss of a trial is the squared difference between that time and the observed one; a
trial where one of them is an avoidance and the other none scores the declared penalty
squared.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from avoidctl.analysis.fit.space import Axis
from avoidctl.analysis.fit.trials import Trial, TrialLog
from avoidctl.analysis.sweep.budget import DEFAULT_BUDGET_MB
from avoidctl.analysis.sweep.grid import (
    SENSING_FIELDS,
    Grid,
    SweepParam,
    build_grid,
)
from avoidctl.analysis.sweep.simulate import first_avoidances
from avoidctl.analysis.sweep.workers import Workers
from avoidctl.config.pipeline import Setup, with_overrides
from avoidctl.step.names import RelationshipChoice, RelationshipName

Progress = Callable[[str, float | None], Callable[[float], None]]
"""``progress(description, total)`` starts a stage and returns what to tell of work done."""

SENSING_COLUMN = {name: j for j, (name, _) in enumerate(SENSING_FIELDS)}
INVALID = np.inf  # the loss of a point the profile refuses (possible only in combination)


Settings = tuple[tuple[str, ...], tuple[float, float]]
"""A trial's own ``--set`` values and sensor calibration (a study run's, from its sidecar)."""


@dataclass(frozen=True)
class FitTask:
    """What a fit is made of: the profile, the relationship, the axes, the trials, the
    penalty (in seconds) for an avoidance where none was wanted, or none where one was,
    and the reaction time a mark comes after the moment it marks (``--reaction``).
    A run is a log under one trial's settings: the unit that is replayed."""

    setup: Setup
    relationship: RelationshipName
    axes: list[Axis]
    trials: list[Trial]
    miss_penalty_s: float
    reaction_s: float = 0.0

    @property
    def observed(self) -> np.ndarray:
        """When each trial's person wanted the avoidance: their mark, less the reaction
        time (a mark is the predicted first avoidance plus the reaction); NaN: none."""
        marks = [np.nan if t.observed_s is None else t.observed_s for t in self.trials]
        return np.array(marks) - self.reaction_s

    def runs(self) -> list[tuple[Settings, TrialLog]]:
        """The distinct (settings, log) pairs, in the order of their first trial."""
        seen = {_run_key(t): ((t.overrides, t.calibration), t.log) for t in self.trials}
        return list(seen.values())

    def run_index(self) -> np.ndarray:
        position = {key: i for i, key in enumerate({_run_key(t): None for t in self.trials})}
        return np.array([position[_run_key(t)] for t in self.trials])


def _run_key(trial: Trial) -> tuple[object, ...]:
    return trial.overrides, trial.calibration, id(trial.log)


def losses(predicted: np.ndarray, observed: np.ndarray, penalty_s: float) -> np.ndarray:
    """Each trial's loss (NaN: no avoidance), broadcast over leading axes of ``predicted``."""
    both = ~np.isnan(predicted) & ~np.isnan(observed)
    missed = np.isnan(predicted) != np.isnan(observed)
    squared = np.where(both, (np.nan_to_num(predicted) - np.nan_to_num(observed)) ** 2, 0.0)
    out: np.ndarray = np.where(missed, penalty_s**2, squared)
    return out


def misses(predicted: np.ndarray, observed: np.ndarray) -> int:
    return int(np.count_nonzero(np.isnan(predicted) != np.isnan(observed)))


def rmse_s(predicted: np.ndarray, observed: np.ndarray) -> float | None:
    """Over the trials where both the model and the person avoided."""
    both = ~np.isnan(predicted) & ~np.isnan(observed)
    if not both.any():
        return None
    return float(np.sqrt(np.mean((predicted[both] - observed[both]) ** 2)))


TABLE_BYTES = 32 * 2**20  # the per-trial losses kept of the fit's two grids, in all
CHUNK_BYTES = 8 * 2**20  # a chunk of trials' predictions and loss temporaries at a grid's points
LOSS_ARRAYS = 6  # arrays of a point x trial each that scoring a chunk holds at once


@dataclass(frozen=True)
class GridLoss:
    """A grid swept: its points, each one's loss summed over the trials, and the per-trial
    losses (``table``) of its best points: all of them when half of TABLE_BYTES holds
    them (a fit of a few thousand trials), else as many of the best as it holds. Only
    those can be a bootstrap sample's best: a sample of thousands of trials picks near
    the minimum of all of them."""

    points: np.ndarray
    totals: np.ndarray
    volumes: np.ndarray
    table: LossTable

    @property
    def lowest(self) -> int:
        return int(np.argmin(self.totals))

    def __add__(self, other: GridLoss) -> GridLoss:
        return GridLoss(
            np.vstack([self.points, other.points]),
            np.concatenate([self.totals, other.totals]),
            np.concatenate([self.volumes, other.volumes]),
            self.table + other.table,
        )

    def centre(self) -> np.ndarray:
        """The centre (by volume) of the points sharing the least total: the estimate of
        a minimum that is a region."""
        points = LossTable(self.points, np.empty((len(self.points), 0)), self.volumes)
        centre: np.ndarray = points.best(self.totals[:, None])[0]
        return centre


def grid_table(
    task: FitTask, units: Sequence[np.ndarray], spacing: float, progress: Progress, workers: Workers
) -> GridLoss:
    """Every combination of the per-axis unit values (the last axis varying fastest, as
    the sweep orders them; ``spacing`` apart), scored over the trials by sweeps of a
    chunk of the runs' logs at a time, so that what is held at once is one chunk's
    predictions (CHUNK_BYTES) and the per-trial losses kept. When the grid's are more
    than TABLE_BYTES / 2, a first sweep sums each point's loss and a second keeps the
    per-trial losses of the best points only: no array of trials x grid is ever held."""
    params = [
        SweepParam(a.override, [repr(a.value(u)) for u in us.tolist()])
        for a, us in zip(task.axes, units, strict=True)
    ]
    points = np.array(list(itertools.product(*units)), dtype=float)
    count, trials = len(points), len(task.trials)
    rel = RelationshipChoice(name=task.relationship)
    settings = list(dict.fromkeys(s for s, _ in task.runs()))
    checking = progress("checking the grid", float(count * len(settings)))
    grids = {
        s: _calibrated(
            build_grid(with_overrides(task.setup, list(s[0])), params, rel, None, checking), s[1]
        )
        for s in settings
    }
    rows = max(1, TABLE_BYTES // (2 * 4 * max(trials, 1)))  # float32, half for each grid
    kept = np.arange(count) if count <= rows else None
    per_trial = np.empty((count if kept is not None else 0, trials), dtype=np.float32)
    totals = _scored(task, grids, None, per_trial if kept is not None else None, progress, workers)
    if kept is None:  # the best points' per-trial losses, from a second sweep of them alone
        kept = np.sort(np.argsort(totals, kind="stable")[:rows])
        per_trial = np.empty((rows, trials), dtype=np.float32)
        _scored(task, grids, kept, per_trial, progress, workers)
    table = LossTable.of_grid(points[kept], per_trial, spacing)
    return GridLoss(points, totals, np.full(count, table.volumes[0]), table)


def _scored(
    task: FitTask,
    grids: dict[Settings, Grid],
    subset: np.ndarray | None,
    into: np.ndarray | None,
    progress: Progress,
    workers: Workers,
) -> np.ndarray:
    """Each combination's (or ``subset``'s) loss summed over the trials, from sweeps of
    each settings' runs a chunk of logs at a time; with ``into``, each trial's too (a row
    per combination, a column per trial)."""
    runs = task.runs()
    index = task.run_index()
    order = np.argsort(index, kind="stable")
    of_run = np.split(order, np.flatnonzero(np.diff(index[order])) + 1)  # each run's trials
    observed, penalty = task.observed, task.miss_penalty_s
    count = next(iter(grids.values())).count if subset is None else len(subset)
    frames = sum(len(log.readings) for _, log in runs)
    what = "sweeping" if subset is None else "keeping the trials' losses of the best"
    sweeping = progress(f"{what} {count:,} combinations", float(count * frames))
    totals = np.zeros(count)
    at_once = max(1, CHUNK_BYTES // (8 * LOSS_ARRAYS * count))
    for s, grid in grids.items():  # the runs of each settings, a chunk of their logs a sweep
        grid = grid if subset is None else grid.part(subset)
        mine = [j for j, (sj, _) in enumerate(runs) if sj == s]
        sources = [runs[j][1].source for j in mine]  # one sweep: one pool's start, not a chunk's
        swept = first_avoidances(grid, sources, DEFAULT_BUDGET_MB, sweeping, workers)
        for chunk in _chunked(mine, [len(of_run[j]) for j in mine], at_once):
            by_run = _predicted(grid.count, [runs[j][1] for j in chunk], swept)
            trials = np.concatenate([of_run[j] for j in chunk])
            column = np.repeat(np.arange(len(chunk)), [len(of_run[j]) for j in chunk])
            scored = losses(by_run[:, column], observed[trials], penalty)
            totals += scored.sum(axis=1)
            if into is not None:
                into[:, trials] = scored
        leftover = next(swept, None)  # every log's taken: this ends the sweep, and its pool
        assert leftover is None
    return totals


def _chunked(runs: list[int], sizes: list[int], most: int) -> Iterator[list[int]]:
    """Consecutive runs whose trials (``sizes``) number at most ``most`` (one run at least)."""
    chunk: list[int] = []
    held = 0
    for run, size in zip(runs, sizes, strict=True):
        if chunk and held + size > most:
            yield chunk
            chunk, held = [], 0
        chunk.append(run)
        held += size
    if chunk:
        yield chunk


def _predicted(
    count: int, logs: Sequence[TrialLog], swept: Iterator[tuple[np.ndarray, np.ndarray]]
) -> np.ndarray:
    """Each of ``count`` combinations' predicted time over each log (a column each; NaN:
    no avoidance), from the logs' next results of ``swept`` (``first_avoidances``): the
    crossing in its first avoidance's frame, on the log's clock."""
    by_log = np.full((count, len(logs)), np.nan)
    each = itertools.islice(swept, len(logs))
    for j, (log, (first, fraction)) in enumerate(zip(logs, each, strict=True)):
        fired = first > 0
        by_log[fired, j] = log.crossing_times(first[fired], fraction[fired])
    return by_log


def _calibrated(grid: Grid, calibration: tuple[float, float]) -> Grid:
    """The grid with a run's sensor calibration: build_grid builds every combination at
    none, and the calibration acts only on the distances, which the sweep computes with
    the grid's ``groups`` (the sensing settings of each group of combinations): it is set
    there."""
    if calibration == (1.0, 0.0):
        return grid
    groups = grid.groups.copy()
    groups[:, [SENSING_COLUMN["scale"], SENSING_COLUMN["offset_cm"]]] = calibration
    return dataclasses.replace(grid, groups=groups)


@dataclass(frozen=True)
class LossTable:
    """Points (unit coordinates, one row each), every trial's loss at each, and the volume
    each point stands for (its grid's cell), so that a fine grid's many points count no
    more than the coarse cells they share the cube with."""

    points: np.ndarray
    losses: np.ndarray  # float32: exact enough for sums and 4 bytes a point and trial
    volumes: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "losses", np.asarray(self.losses, dtype=np.float32))

    @classmethod
    def of_grid(cls, points: np.ndarray, losses: np.ndarray, spacing: float) -> LossTable:
        volume = spacing ** points.shape[1]
        return cls(points, losses, np.full(len(points), volume))

    def __add__(self, other: LossTable) -> LossTable:
        return LossTable(
            np.vstack([self.points, other.points]),
            np.vstack([self.losses, other.losses]),
            np.concatenate([self.volumes, other.volumes]),
        )

    def best(self, totals: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """For each column of ``totals`` (a loss per row), a point among the rows sharing
        its least value. That minimum can be a region (where the robot never avoids, say,
        or a key the trials do not reach): with ``rng`` (the bootstrap), a point of it drawn
        by volume, so that a flat minimum shows as wide as it is; without, its centre by
        volume, the estimate."""
        least = totals.min(axis=0)
        tied = totals <= least + 1e-9 * (1.0 + np.abs(least))
        weight = np.where(tied, self.volumes[:, None], 0.0)
        if rng is None:
            centre: np.ndarray = (weight.T @ self.points) / weight.sum(axis=0)[:, None]
            return centre
        keys = np.where(tied, rng.random(totals.shape) ** (1.0 / np.maximum(weight, 1e-300)), -1.0)
        drawn: np.ndarray = self.points[np.argmax(keys, axis=0)]
        return drawn


def resampled(count: int, draws: int, rng: np.random.Generator) -> np.ndarray:
    """``draws`` bootstrap samples of ``count`` trials, as how often each trial is drawn."""
    weights: np.ndarray = rng.multinomial(count, np.full(count, 1.0 / count), size=draws)
    return weights.astype(float)
