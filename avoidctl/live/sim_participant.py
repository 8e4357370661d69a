"""A simulated participant (``study run --sim --sim-participant ...``): someone whose own
tolerance is known, so that the whole chain, run -> export -> fit, can be checked with
no person. After each trial it marks the moment a robot with its constants would first
have avoided, on the trial's own log, plus a reaction time and a reaction's noise
(seeded by participant, place and attempt, and recorded): the mark a participant
pressing space at that moment would have made. The moment is the fit's own prediction
(``fit``'s replay of the trial under the run's settings with these constants on top), so
that a fit told the reaction time can find the constants exactly: the participant is
the fit's model, plus a reaction. A robot with its constants that never avoids, or not
before the trial ended, leaves no mark.
"""

from __future__ import annotations

import bisect
import math
import random
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avoidctl.analysis.fit.space import override_key
from avoidctl.analysis.replay.settings import ReplayOptions, settings_for
from avoidctl.errors import InputError, Problem
from avoidctl.records.sidecar import read_sidecar
from avoidctl.step.names import RelationshipChoice, RelationshipName

TIMING_KEYS = ("reaction_s", "noise_s")


@dataclass(frozen=True, slots=True)
class SimParticipant:
    """The participant's constants (``--set`` keys; a relationship's key is the trial's
    relationship's own), how late it marks (``reaction_s``) and how unevenly (``noise_s``,
    the standard deviation of a normal)."""

    values: dict[str, float]
    reaction_s: float = 0.0
    noise_s: float = 0.0

    @classmethod
    def parse(cls, text: str) -> SimParticipant:
        values: dict[str, float] = {}
        for part in (p.strip() for p in text.split(",") if p.strip()):
            key, equals, value = part.partition("=")
            try:
                number = float(value)
            except ValueError:
                number = math.nan
            if not equals or not key or not math.isfinite(number):
                raise InputError(
                    Problem(
                        f"{part!r}: expected KEY=NUMBER (keys as --set takes them, and "
                        "reaction_s, noise_s)",
                        field="--sim-participant",
                    )
                )
            values[key.strip()] = number
        timing = {key: values.pop(key, 0.0) for key in TIMING_KEYS}
        if min(timing.values()) < 0:
            raise InputError(Problem("reaction_s and noise_s are >= 0", field="--sim-participant"))
        return cls(values, timing["reaction_s"], timing["noise_s"])

    def overrides(self, relationship: RelationshipChoice) -> list[str]:
        """The ``--set`` values of its constants for a trial of ``relationship``."""
        rel = _named(relationship)
        return [f"{override_key(key, rel)}={value!r}" for key, value in self.values.items()]

    def mark(self, log: Path, relationship: RelationshipChoice, seed: str) -> dict[str, Any] | None:
        """Its mark on a trial's log (its run's settings, its own constants on top), or
        None when a robot with its constants does not avoid within the log; ``frame`` is
        the log's frame during which it marks."""
        import numpy as np

        from avoidctl.analysis.fit.replayer import Replayer
        from avoidctl.analysis.fit.table import FitTask
        from avoidctl.analysis.fit.trials import Trial, read_trial_log

        options = ReplayOptions(overrides=self.overrides(relationship))
        pipeline = settings_for(log, options).pipeline
        run = read_sidecar(log)
        calibration = (1.0, 0.0) if run is None else run.calibration
        trial_log = read_trial_log(log, Problem("", str(log)))
        trial = Trial(trial_log, None, "", relationship.name, str(log), (), calibration)
        task = FitTask(pipeline.setup, _named(relationship), [], [trial], 0.0)
        moment = float(Replayer(task).predicted(np.empty(0))[0])
        late = max(self.reaction_s + random.Random(seed).gauss(0.0, self.noise_s), 0.0)
        if math.isnan(moment) or moment + late > trial_log.end_s:
            return None  # no avoidance, or the trial was over before it would have marked
        times = [trial_log.time_of(frame) for frame in range(1, len(trial_log.readings) + 1)]
        return {
            "frame": max(bisect.bisect_right(times, moment + late), 1),
            "time_s": moment + late,
            "by": "sim-participant",
        }

    def as_record(self, seed: str) -> dict[str, Any]:
        return {
            "values": self.values,
            "reaction_s": self.reaction_s,
            "noise_s": self.noise_s,
            "seed": seed,
        }


def _named(relationship: RelationshipChoice) -> RelationshipName:
    """The trial's relationship by name: its constants are a relationship's own, and the
    fit, whose prediction marks the trial, replays relationships by name."""
    if relationship.name is None:
        raise InputError(
            Problem(
                f"a condition at closeness {relationship.value} has no relationship by name "
                "for the participant's keys and the fit's replay",
                field="--sim-participant",
            )
        )
    return relationship.name
