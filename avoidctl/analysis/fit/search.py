"""Fitting profile values to people: the values under which the model's first avoidance
comes when each trial's person wanted it, with a bootstrap interval for each.

The predicted time is the crossing of the threshold placed inside its frame (see
``table``), so the loss moves continuously with the parameters, except where a trial's
first avoidance appears, disappears (the miss penalty) or jumps to an earlier approach:
local minima, and flat regions where the parameters change nothing (a robot that never
avoids). So the search is global first and local after: a coarse grid over the bounds,
computed by the vectorized sweep (thousands of combinations at once), then a
derivative-free local search (Nelder-Mead, in the unit cube of the bounds), each step of
which replays the trials at one point: a short one from each of the best few cells that
are not neighbours, to see whose valley is lowest, then the best of them followed until
it closes in on its minimum (on a continuous loss it converges; on a loss in whole
frames it stopped on the first flat step); then a finer grid around the best point (and
a search from its best cell, if that is better). A minimum that is a flat region is
estimated by its centre. The answer is never worse than the best point of either grid,
nor than a point the user names (``--check``): one better than the grid's best cell is
a start of the local search, and one still better than where the searches ended is the
answer. The bootstrap below re-picks among the points whose per-trial losses the grids
kept: all of them for a fit of a few thousand trials, each grid's best beyond that
(``GridLoss``), so that memory stays bounded.

The interval: a bootstrap (of participants or of trials, see ``certainty``; seeded), each
sample re-picking the best point of the coarse and fine grids and the refined point, from the
per-trial loss table the sweeps computed, with no replay per sample (a flat minimum: a
point of it drawn by the volume it covers, so that a key the data cannot pin down gets an
interval as wide as the region). The 2.5th and 97.5th percentiles of those picks are the
95 % interval; their resolution is the fine grid's step near the best point, the coarse
grid's away from it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from avoidctl.analysis.fit.certainty import (
    CORRELATION,
    Certainty,
    Estimate,
    certainty,
    group_sampling,
)
from avoidctl.analysis.fit.replayer import Replayer
from avoidctl.analysis.fit.table import (
    FitTask,
    GridLoss,
    LossTable,
    Progress,
    grid_table,
    losses,
    misses,
    rmse_s,
)
from avoidctl.analysis.sweep.workers import Report, Workers

STARTS = 4  # local searches, from the best distinct cells of the coarse grid
SCOUTING_PER_KEY = 15  # each start's first look (replays per fitted key): which is best
EVALUATIONS_PER_KEY = 60  # a local search's budget of replays to its minimum, per fitted key
MAX_PER_AXIS = 64
# one replay of the trials at a point, measured (40 trials of 300 frames: 12 ms): a profile
# built for each settings, each run's s and first crossing, each frame of them
PROFILE_BUILD_S, RUN_S, FRAME_STEP_S = 2.5e-3, 1e-4, 7e-7
# a pool's worker imports scipy.optimize before its first local search (about a second)
# where no fork server has imported it: the estimate errs long, so the default pool is
# only chosen less often
WORKER_IMPORT_S = 1.0


@dataclass(frozen=True)
class Check:
    """A point the user named (``--check``, unit coordinates), the trials' summed loss
    there, and whether it beat the coarse grid's best cell (a local search started from it)."""

    point: np.ndarray
    loss: float
    start: bool


@dataclass(frozen=True)
class Fit:
    """The group's fit: the point, the values with their intervals (and their method, the
    keys' correlations), the trials' predicted times there; ``coarse`` is the coarse grid
    (for the loss figure), ``table`` the points whose per-trial losses are kept (for the
    bootstrap and the participants' fits), and ``checks`` the points the user named."""

    task: FitTask
    point: np.ndarray
    sure: Certainty
    predicted: np.ndarray
    coarse: GridLoss
    table: LossTable
    step: float  # the coarse grid's spacing in unit coordinates
    checks: list[Check] = field(default_factory=list)

    @property
    def params(self) -> dict[str, Estimate]:
        return self.sure.params

    @property
    def rmse_s(self) -> float | None:
        return rmse_s(self.predicted, self.task.observed)

    @property
    def misses(self) -> int:
        return misses(self.predicted, self.task.observed)

    @property
    def mean_loss(self) -> float:
        return float(losses(self.predicted, self.task.observed, self.task.miss_penalty_s).mean())


def per_axis(keys: int, grid_size: int) -> int:
    """Values per axis of a product grid of about ``grid_size`` points (3 to 64)."""
    return max(3, min(MAX_PER_AXIS, math.floor(float(grid_size ** (1 / keys)) + 1e-9)))


def fit_group(
    task: FitTask,
    grid_size: int,
    draws: int,
    seed: int,
    progress: Progress,
    workers: Workers,
    checks: Sequence[np.ndarray] = (),
) -> Fit:
    """The global search, the local refinement (from each start at once, on ``workers``),
    the fine grid and the bootstrap. Each of ``checks`` (points the user names) is scored;
    one better than the coarse grid's best cell is a start of the local search too. The
    answer is the best of all that was scored: never worse than a grid's best point or a
    check."""
    keys = len(task.axes)
    m = per_axis(keys, grid_size)
    step = 1.0 / (m - 1)
    coarse = grid_table(task, [np.linspace(0, 1, m)] * keys, step, progress, workers)
    observed, penalty = task.observed, task.miss_penalty_s
    replayer = Replayer(task)
    best_cell = coarse.totals[coarse.lowest]
    checked = [
        Check(u, loss, bool(loss < best_cell)) for u in checks for loss in [replayer.loss(u)]
    ]
    starts = [coarse.points[i] for i in distinct_best(coarse.points, coarse.totals, step)]
    starts += [c.point for c in checked if c.start]
    budget, scouting = EVALUATIONS_PER_KEY * keys, SCOUTING_PER_KEY * keys
    tick = progress("refining from the best cells", float(len(starts) * scouting + budget))
    scouted = list(
        workers.map(
            _refined,
            _Refining(replayer, step, scouting),
            starts,
            tick,
            len(starts) * scouting * replay_seconds(task),
            WORKER_IMPORT_S,
        )
    )
    point, loss = min(scouted, key=lambda r: r[1])
    # the best start's valley, followed to its minimum
    point, loss = min(
        [(point, loss), refine(replayer.loss, point, step / 4, budget, tick)], key=lambda r: r[1]
    )
    odd = m | 1  # the fine grid's values per axis: the point itself among them
    fine_step = 2 * step / (odd - 1)
    fine_axes = [np.unique(np.clip(np.linspace(u - step, u + step, odd), 0, 1)) for u in point]
    fine = grid_table(task, fine_axes, fine_step, progress, workers)
    if fine.totals[fine.lowest] < loss:  # a finer cell beats the search: search from it
        tick = progress("refining from the finer cell", float(budget))
        again = refine(replayer.loss, fine.points[fine.lowest], fine_step, budget, tick)
        point, loss = min([(point, loss), again], key=lambda r: r[1])
    grids = coarse + fine
    # a flat minimum: its centre, the estimate, when it is as good as the search's point
    centre = grids.centre()
    if (scored := replayer.loss(centre)) <= loss:
        point, loss = centre, scored
    # never worse than the grids' best point (should the search have ended worse) or a check
    for candidate, scored in [
        (grids.points[grids.lowest], replayer.loss(grids.points[grids.lowest])),
        *((c.point, c.loss) for c in checked),
    ]:
        if scored < loss:
            point, loss = candidate, scored
    at_point = replayer.predicted(point)
    table = grids.table + LossTable.of_grid(
        point[None, :], losses(at_point, observed, penalty)[None, :], fine_step
    )
    rng = np.random.default_rng(seed)
    sampling = group_sampling([t.participant for t in task.trials], draws, rng)
    picks = table.best(table.losses @ sampling.weights.T, rng)
    sure = certainty(task.axes, point, picks, sampling)
    return Fit(task, point, sure, at_point, coarse, table, step, checked)


@dataclass(frozen=True)
class _Refining:
    """What a local search from a start needs, shipped once to each worker: one Replayer
    for all the starts it runs, which senses each trial once (2,000 trials took 1.6 s)."""

    replayer: Replayer
    step: float
    budget: int


def _refined(shared: _Refining, start: np.ndarray, report: Report) -> tuple[np.ndarray, float]:
    """One local search of the group's loss (a worker's task)."""
    return refine(shared.replayer.loss, start, shared.step, shared.budget, report)


def replay_seconds(task: FitTask) -> float:
    """About how long one replay of the trials takes (whether a pool is worth starting)."""
    runs = task.runs()
    settings = len({s for s, _ in runs})
    frames = sum(len(log.readings) for _, log in runs)
    return settings * PROFILE_BUILD_S + len(runs) * RUN_S + frames * FRAME_STEP_S


def distinct_best(points: np.ndarray, totals: np.ndarray, step: float) -> list[int]:
    """The STARTS best cells no two of which are neighbours: a valley's runner-up cells
    would only lead the local search back to the same minimum."""
    chosen: list[int] = []
    for i in np.argsort(totals, kind="stable").tolist():
        if all(np.abs(points[i] - points[j]).max() > 1.5 * step for j in chosen):
            chosen.append(i)
            if len(chosen) == STARTS:
                break
    return chosen


def refine(
    objective: Callable[[np.ndarray], float],
    start: np.ndarray,
    step: float,
    budget: int,
    tick: Callable[[int], None],
) -> tuple[np.ndarray, float]:
    """Nelder-Mead from a grid cell, inside the unit cube, its first simplex one grid step
    along each axis (toward the inside), so that it first looks at the cell's
    neighbourhood; (point, loss)."""
    from scipy.optimize import minimize  # type: ignore[import-untyped]

    simplex = [start.copy()]
    for k in range(len(start)):
        vertex = start.copy()
        vertex[k] += step if start[k] + step <= 1 else -step
        simplex.append(vertex)

    def counted(u: np.ndarray) -> float:
        tick(1)
        return objective(u)

    result = minimize(
        counted,
        start,
        method="Nelder-Mead",
        bounds=[(0.0, 1.0)] * len(start),
        options={
            "initial_simplex": np.array(simplex),
            "xatol": 1e-3,
            "fatol": math.inf,
            "maxfev": budget,
        },
    )
    return np.clip(np.asarray(result.x, dtype=float), 0, 1), float(result.fun)


def as_json(fit: Fit, participants: list[dict[str, Any]]) -> dict[str, Any]:
    """``--json``: the relationship, each key's value and interval (and the trials and
    participants behind it), the intervals' method, the keys' correlations, the reaction
    time the marks were taken to include, the fit's RMSE and misses, the participants'
    fits (empty without --per-participant), its mean loss a trial and the ``--check``
    points'."""
    return {
        "relationship": fit.task.relationship.value,
        "params": {key: found.as_json() for key, found in fit.params.items()},
        "interval": fit.sure.method,
        "correlation": CORRELATION,
        "correlations": [pair.as_json() for pair in fit.sure.correlations],
        "reaction_s": fit.task.reaction_s,
        "rmse_s": fit.rmse_s,
        "trials": len(fit.task.trials),
        "participants": fit.sure.participants,
        "misses": fit.misses,
        "per_participant": participants,
        "loss": fit.mean_loss,
        "checks": [check_json(fit, c) for c in fit.checks],
    }


def check_json(fit: Fit, check: Check) -> dict[str, Any]:
    """A ``--check`` point: its values, its mean loss a trial beside the fit's, whether a
    local search started from it and whether it is the answer."""
    return {
        "params": {a.key: a.value(u) for a, u in zip(fit.task.axes, check.point, strict=True)},
        "loss": check.loss / len(fit.task.trials),
        "fit_loss": fit.mean_loss,
        "searched_from": check.start,
        "is_answer": bool(np.array_equal(check.point, fit.point)),
    }
