"""Per-participant fits with partial pooling toward the group.

Participant p's values minimise, in the unit cube of the bounds,

    J_p(u) = (sum of p's trial losses at u) / sigma^2 + sum_k (u_k - g_k)^2 / tau_k^2

a normal prior centred on the group's point g. sigma^2 is one trial's noise: the mean
loss per trial when each participant is fitted to their own trials alone (at least
(0.05 s)^2), so the first term counts p's trials in units of that noise. tau_k is how
much participants really differ along key k: the spread of their own estimates beyond
what their sampling noise (each one's bootstrap variance) explains, DerSimonian and
Laird's random-effects estimate, at least TAU_MIN. So a participant with few trials, or
trials that say little, has little evidence against the prior and stays near the group;
one with many informative trials is fitted by them; and when participants differ no more
than noise would make them, all stay near the group. Each participant's interval is the
bootstrap of their own trials under the same prior, from the loss table, as for the group.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from avoidctl.analysis.fit.certainty import Certainty, Estimate, certainty, own_sampling
from avoidctl.analysis.fit.replayer import Replayer
from avoidctl.analysis.fit.search import (
    EVALUATIONS_PER_KEY,
    WORKER_IMPORT_S,
    Fit,
    refine,
    replay_seconds,
)
from avoidctl.analysis.fit.table import (
    FitTask,
    LossTable,
    Progress,
    losses,
    misses,
    rmse_s,
)
from avoidctl.analysis.fit.trials import Trial
from avoidctl.analysis.sweep.workers import Report, Workers
from avoidctl.errors import InputError, Problem

TAU_MIN = 0.02  # in unit coordinates: 2 % of a key's bounds
SIGMA_MIN_S = 0.05


@dataclass(frozen=True)
class ParticipantFit:
    name: str
    trials: np.ndarray  # indices into the task's trials
    sure: Certainty
    unpooled: dict[str, float]
    predicted: np.ndarray
    observed: np.ndarray

    @property
    def params(self) -> dict[str, Estimate]:
        return self.sure.params

    def as_json(self) -> dict[str, Any]:
        return {
            "participant": self.name,
            "trials": len(self.trials),
            "params": {
                key: {**estimate.as_json(), "unpooled": self.unpooled[key]}
                for key, estimate in self.params.items()
            },
            "interval": self.sure.method,
            "correlations": [pair.as_json() for pair in self.sure.correlations],
            "rmse_s": rmse_s(self.predicted, self.observed),
            "misses": misses(self.predicted, self.observed),
        }


def participants_of(trials: list[Trial]) -> dict[str, np.ndarray]:
    """Each participant's trial indices, in the order they first appear; every trial must
    name its participant."""
    unnamed = [t.where for t in trials if not t.participant]
    if len(unnamed) == len(trials):
        raise InputError(Problem("--per-participant: no trial names its participant"))
    if unnamed:
        raise InputError(
            [Problem("--per-participant: empty", where, field="participant") for where in unnamed]
        )
    names = list(dict.fromkeys(t.participant for t in trials))
    return {
        name: np.array([i for i, t in enumerate(trials) if t.participant == name]) for name in names
    }


def fit_participants(
    fit: Fit, draws: int, seed: int, progress: Progress, workers: Workers
) -> list[ParticipantFit]:
    """Each participant's pooled fit (their local searches at once, on ``workers``) and
    bootstrap interval."""
    task, table = fit.task, fit.table
    groups = participants_of(task.trials)
    rng = np.random.default_rng(seed)
    samplings = {name: own_sampling(len(idx), draws, rng) for name, idx in groups.items()}
    samples = {name: sampling.weights for name, sampling in samplings.items()}
    own = {name: _best(table, table.losses[:, idx]) for name, idx in groups.items()}
    alone = sum(float(table.losses[:, idx].sum(axis=1).min()) for idx in groups.values())
    sigma2 = max(alone / len(task.trials), SIGMA_MIN_S**2)
    noise = np.array(
        [
            table.best(table.losses[:, idx] @ samples[name].T, rng).var(axis=0)
            for name, idx in groups.items()
        ]
    )
    tau2 = _between(np.array(list(own.values())), noise)
    prior = _spread(table.points, fit.point, tau2)
    replayer = Replayer(task)
    budget = EVALUATIONS_PER_KEY * len(task.axes)
    tick = progress("fitting each participant", float(len(groups) * budget))
    starts = [
        (idx, _best(table, table.losses[:, idx] / sigma2 + prior[:, None] / len(idx)))
        for idx in groups.values()
    ]
    shared = _Pooled(task, fit.point, tau2, sigma2, fit.step, budget)
    # each replays only their own trials: all of them, about the group's one replay each step
    points = workers.map(
        _refined, shared, starts, tick, budget * replay_seconds(task), WORKER_IMPORT_S
    )
    out = []
    for (name, idx), point in zip(groups.items(), points, strict=True):
        predicted, observed = replayer.predicted(point, idx), task.observed[idx]
        # the bootstrap re-picks among the grid and the refined point, under the prior
        mine = LossTable(table.points, table.losses[:, idx], table.volumes) + LossTable(
            point[None, :],
            losses(predicted, observed, task.miss_penalty_s)[None, :],
            table.volumes[-1:],
        )
        penalty = _spread(mine.points, fit.point, tau2)
        picks = mine.best(mine.losses @ samples[name].T / sigma2 + penalty[:, None], rng)
        sure = certainty(task.axes, point, picks, samplings[name])
        unpooled = {axis.key: axis.value(float(own[name][k])) for k, axis in enumerate(task.axes)}
        out.append(ParticipantFit(name, idx, sure, unpooled, predicted, observed))
    return out


@dataclass(frozen=True)
class _Pooled:
    """What a participant's search needs besides their trials, shipped once to each
    worker: the task, the prior (centre ``point``, spread ``tau2``), the noise, the step."""

    task: FitTask
    point: np.ndarray
    tau2: np.ndarray
    sigma2: float
    step: float
    budget: int


def _refined(shared: _Pooled, item: tuple[np.ndarray, np.ndarray], report: Report) -> np.ndarray:
    """One participant's local search, from ``start``, under the prior (a worker's task)."""
    idx, start = item
    replayer = Replayer(shared.task)

    def objective(u: np.ndarray) -> float:
        spread = _spread(u[None, :], shared.point, shared.tau2)
        return replayer.loss(u, idx) / shared.sigma2 + float(spread[0])

    point, _ = refine(objective, start, shared.step, shared.budget, report)
    return point


def _spread(points: np.ndarray, centre: np.ndarray, tau2: np.ndarray) -> np.ndarray:
    """The prior's term: sum_k (u_k - g_k)^2 / tau_k^2 for each row of ``points``."""
    spread: np.ndarray = ((points - centre) ** 2 / tau2).sum(axis=1)
    return spread


def _between(estimates: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """tau^2 per axis, DerSimonian and Laird's way: the participants' own estimates
    weighted by their precision (1 / bootstrap variance, at most 1 / TAU_MIN^2), their
    spread beyond what that noise explains; infinite (no pooling) for one participant."""
    count = len(estimates)
    if count < 2:
        return np.full(estimates.shape[1], np.inf)
    w = 1.0 / np.maximum(noise, TAU_MIN**2)
    mean = (w * estimates).sum(axis=0) / w.sum(axis=0)
    q = (w * (estimates - mean) ** 2).sum(axis=0)
    scale = w.sum(axis=0) - (w**2).sum(axis=0) / w.sum(axis=0)
    tau2: np.ndarray = np.maximum((q - (count - 1)) / scale, TAU_MIN**2)
    return tau2


def _best(table: LossTable, per_trial: np.ndarray) -> np.ndarray:
    """The centre of the table's points with the least summed loss over the trials given."""
    best: np.ndarray = table.best(per_trial.sum(axis=1, keepdims=True))[0]
    return best
