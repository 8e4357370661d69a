"""The model's first avoidance for the trials: at every point of a grid (the sweep,
vectorized) or at one point (the model's step over each log), and the loss it scores.

Both give the very frame ``replay --set ... --json`` reports as ``first_avoid_frame``,
turned into the log's time as replay turns it (``first_avoid_time_s``). The loss of a
trial is the squared difference between that time and the observed one; a trial where
one of them is an avoidance and the other none scores the declared penalty squared.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from avoidctl.analysis.fit.space import Axis, overrides
from avoidctl.analysis.fit.trials import Trial, TrialLog
from avoidctl.analysis.sweep.grid import Grid, SweepParam, build_grid
from avoidctl.analysis.sweep.simulate import DEFAULT_BUDGET_MB, run_sweep
from avoidctl.analysis.sweep.workers import Workers
from avoidctl.config.pipeline import Pipeline, Setup, with_overrides
from avoidctl.errors import InputError
from avoidctl.step.model import Params, State, advance
from avoidctl.step.names import RelationshipChoice, RelationshipName

Progress = Callable[[str, float | None], Callable[[float], None]]
"""``progress(description, total)`` starts a stage and returns what to tell of work done."""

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


def grid_table(
    task: FitTask, units: Sequence[np.ndarray], progress: Progress, workers: Workers
) -> tuple[np.ndarray, np.ndarray]:
    """(points, predicted): every combination of the per-axis unit values, one row each
    (the last axis varying fastest, as the sweep orders them), and the predicted time of
    every trial at each (NaN: no avoidance), from a sweep over each run's log."""
    params = [
        SweepParam(a.override, [repr(a.value(u)) for u in us.tolist()])
        for a, us in zip(task.axes, units, strict=True)
    ]
    points = np.array(list(itertools.product(*units)), dtype=float)
    count = len(points)
    rel = RelationshipChoice(name=task.relationship)
    runs = task.runs()
    settings = list(dict.fromkeys(s for s, _ in runs))
    checking = progress("checking the grid", float(count * len(settings)))
    grids = {
        s: _calibrated(
            build_grid(with_overrides(task.setup, list(s[0])), params, rel, None, checking), s[1]
        )
        for s in settings
    }
    frames = sum(len(log.readings) for _, log in runs)
    sweeping = progress(f"sweeping {count:,} combinations", float(count * frames))
    by_run = np.full((count, len(runs)), np.nan)
    first = np.zeros(count, dtype=np.int64)
    for s in settings:  # the runs of each settings in one sweep: its logs at once
        mine = [j for j, (sj, _) in enumerate(runs) if sj == s]
        rows = run_sweep(
            grids[s], [runs[j][1].source for j in mine], DEFAULT_BUDGET_MB, sweeping, workers
        )
        for j in mine:
            for c, row in enumerate(itertools.islice(rows, count)):
                first[c] = row["first_avoid_frame"] or 0
            fired = first > 0
            by_run[fired, j] = runs[j][1].times_of(first[fired])
    return points, by_run[:, task.run_index()]


def _calibrated(grid: Grid, calibration: tuple[float, float]) -> Grid:
    """The grid with a run's sensor calibration: build_grid builds every combination at
    none, and the calibration acts only on the distances, which the sweep computes with
    the grid's ``groups`` (one Params per group of combinations): it is set there."""
    if calibration == (1.0, 0.0):
        return grid
    scale, offset = calibration
    groups = [dataclasses.replace(p, scale=scale, offset_cm=offset) for p in grid.groups]
    return dataclasses.replace(grid, groups=groups)


class Replayer:
    """The trials replayed at one point: the profile built with each run's settings and
    the point's overrides, the model's step run over each log's readings (the step replay
    runs first: the first avoidance is the first frame it fires)."""

    def __init__(self, task: FitTask) -> None:
        self.task = task
        self.runs = task.runs()
        self.index = task.run_index()
        self.rel = RelationshipChoice(name=task.relationship)

    def predicted(self, point: np.ndarray, trials: np.ndarray | None = None) -> np.ndarray:
        """Each trial's (or those ``trials`` index) predicted time; an InputError when the
        profile refuses the point."""
        chosen = self.index if trials is None else self.index[trials]
        fitted = overrides(self.task.axes, point)
        built: dict[Settings, Params] = {}
        times = {}
        for j in np.unique(chosen).tolist():
            (sets, calibration), log = self.runs[j]
            if (sets, calibration) not in built:
                setup = with_overrides(self.task.setup, [*sets, *fitted])
                pipe = Pipeline.build(setup, self.rel, None, calibration)
                built[sets, calibration] = pipe.params
            _, frames = advance(built[sets, calibration], State(), log.readings)
            fired = np.flatnonzero(frames.fired)
            times[j] = log.time_of(int(fired[0]) + frames.first) if len(fired) else np.nan
        return np.array([times[j] for j in chosen.tolist()])

    def loss(self, point: np.ndarray, trials: np.ndarray | None = None) -> float:
        """The summed loss of the trials (all, or ``trials``) at ``point``."""
        try:
            predicted = self.predicted(point, trials)
        except InputError:
            return float(INVALID)
        observed = self.task.observed if trials is None else self.task.observed[trials]
        return float(losses(predicted, observed, self.task.miss_penalty_s).sum())


@dataclass(frozen=True)
class LossTable:
    """Points (unit coordinates, one row each), every trial's loss at each, and the volume
    each point stands for (its grid's cell), so that a fine grid's many points count no
    more than the coarse cells they share the cube with."""

    points: np.ndarray
    losses: np.ndarray
    volumes: np.ndarray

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
        its least value. The loss is piecewise constant, so that minimum is a region: with
        ``rng`` (the bootstrap), a point of it drawn by volume, so that a flat minimum shows
        as wide as it is; without, its centre by volume, the estimate."""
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
