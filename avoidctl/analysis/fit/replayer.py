"""The trials replayed at one point of a fit: each trial's predicted first avoidance,
for the local searches and the answer's own figures. The profile is built once a point
for each run's settings; what the model senses is stepped once a run; n is kept while the
point leaves the curve unchanged; and s, so the first crossing, is computed for all the
trials at once (``first_crossings``), bit for bit as a replay of each computes it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from avoidctl.analysis.fit.space import overrides
from avoidctl.analysis.fit.table import INVALID, FitTask, Settings, losses
from avoidctl.analysis.fit.trials import TrialLog
from avoidctl.analysis.sweep.figures import crossing_fraction
from avoidctl.analysis.sweep.grid import sensing_key
from avoidctl.config.pipeline import Pipeline, with_overrides
from avoidctl.errors import InputError
from avoidctl.step.model import Params, State, advance
from avoidctl.step.names import RelationshipChoice
from avoidctl.step.readings import dislike
from avoidctl.step.recurrence import decayed_sums

CROSSING_CELLS = 1 << 18  # frames x logs of s computed at once


class Replayer:
    """The trials replayed at one point: the profile built with each run's settings and
    the point's overrides, and the model over each log's readings. What the model senses
    (the distances and approach speeds, from the calibration, clamp, missing-reading and
    median settings) is stepped once per run and such settings, by the model's own step;
    n and s, and so the first crossing, at every point (``first_crossings``)."""

    def __init__(self, task: FitTask) -> None:
        self.task = task
        self.runs = task.runs()
        self.index = task.run_index()
        self.rel = RelationshipChoice(name=task.relationship)
        self.sensed: dict[tuple[int, tuple[float | int, ...]], Sensed] = {}
        self.dislike: dict[int, tuple[Any, np.ndarray]] = {}  # each run's last n, and its shape

    def predicted(self, point: np.ndarray, trials: np.ndarray | None = None) -> np.ndarray:
        """Each trial's (or those ``trials`` index) predicted time; an InputError when the
        profile refuses the point."""
        chosen = self.index if trials is None else self.index[trials]
        fitted = overrides(self.task.axes, point)
        built: dict[Settings, tuple[Params, tuple[float | int, ...]]] = {}  # and its sensing
        each: dict[Settings, list[int]] = {}  # the runs of each settings: one Params
        for j in np.unique(chosen).tolist():
            (sets, calibration), log = self.runs[j]
            if (sets, calibration) not in built:
                setup = with_overrides(self.task.setup, [*sets, *fitted])
                p = Pipeline.build(setup, self.rel, None, calibration).params
                built[sets, calibration] = p, sensing_key(p)
            p, sensing = built[sets, calibration]
            key = (j, sensing)
            if key not in self.sensed:
                _, frames = advance(p, State(), log.readings)
                self.sensed[key] = Sensed(frames.distance_cm, frames.approach_cm_s)
            shape = (key, p.a, p.b, p.personal_space_cm, p.approach_gain, p.approach_ref_cm_s)
            if self.dislike.get(j, (None,))[0] != shape:  # n changes only with these
                sensed = self.sensed[key]
                self.dislike[j] = shape, dislike(p, sensed.distance_cm, sensed.approach_cm_s)
            each.setdefault((sets, calibration), []).append(j)
        times: dict[int, float] = {}
        for settings, runs in each.items():
            logs, ns = [self.runs[j][1] for j in runs], [self.dislike[j][1] for j in runs]
            times.update(zip(runs, first_crossings(built[settings][0], logs, ns), strict=True))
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
class Sensed:
    """A log as the model sensed it: each frame's distance and approach speed (cm/s)."""

    distance_cm: np.ndarray
    approach_cm_s: np.ndarray


def first_crossings(p: Params, logs: Sequence[TrialLog], ns: Sequence[np.ndarray]) -> list[float]:
    """When the model's s first passes its threshold over each log (NaN: it never does),
    computed as the step computes it up to its first avoidance (``ns``: each log's n, from
    the distances and approach speeds; s = n + c s from s_0 = 0; no long-term strain or
    expression, which a fit refuses): at that frame k, s rose from s_{k-1} <= e_th to
    s_k > e_th, and the crossing is placed that far along the straight line between the
    two frames' times (``TrialLog.crossing_times``). The logs' s are computed together,
    as the columns of one array (``decayed_sums``, bit for bit each log's own), some logs
    of alike length at a time (CROSSING_CELLS): a log of a few seconds took a fit's
    replay some 200 us on its own, mostly Python's."""
    times = [math.nan] * len(ns)
    by_length = sorted(range(len(ns)), key=lambda k: len(ns[k]))
    at = 0
    while at < len(by_length):
        end = at + 1
        while end < len(by_length) and len(ns[by_length[end]]) * (end + 1 - at) <= CROSSING_CELLS:
            end += 1
        batch = by_length[at:end]
        at = end
        lengths = np.array([len(ns[k]) for k in batch])
        if not lengths[-1]:
            continue  # no frame: no crossing
        n = np.zeros((int(lengths[-1]), len(batch)))  # +0 after a log's end: s only decays
        for column, k in enumerate(batch):
            n[: lengths[column], column] = ns[k]
        s = decayed_sums(n, np.full(len(batch), p.decay), np.zeros(len(batch)))
        over = (s > p.tolerance) & (np.arange(len(n))[:, None] < lengths)
        crossed = np.flatnonzero(over.any(axis=0))
        frame = over[:, crossed].argmax(axis=0)
        before = np.where(frame > 0, s[np.maximum(frame - 1, 0), crossed], 0.0)
        fraction = crossing_fraction(before, s[frame, crossed], p.tolerance)
        for column, i, part in zip(
            crossed.tolist(), frame.tolist(), fraction.tolist(), strict=True
        ):
            log = logs[batch[column]]
            times[batch[column]] = float(log.crossing_times(np.array([i + 1]), np.array([part]))[0])
    return times
