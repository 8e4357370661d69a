"""A simulated participant (``study run --sim --sim-participant ...``): someone whose own
tolerance is known, so that the whole chain, run -> export -> fit, can be checked with
no person. After each trial it marks the moment a robot with its constants would first
have avoided, on the trial's own log, plus a reaction time and a reaction's noise
(seeded by participant, place and attempt, and recorded): the mark a participant
pressing space at that moment would have made. A robot with its constants that never
avoids, or not before the trial ended, leaves no mark.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avoidctl.analysis.fit.space import override_key
from avoidctl.analysis.replay.settings import ReplayOptions, settings_for
from avoidctl.errors import InputError, Problem
from avoidctl.records.distance_log import read_distance_log
from avoidctl.step.names import RelationshipChoice
from avoidctl.step.rate import FPS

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
        if not self.values:
            return []
        if relationship.name is None:
            raise InputError(
                Problem(
                    f"a condition at closeness {relationship.value} has no relationship of "
                    "its own for the participant's keys",
                    field="--sim-participant",
                )
            )
        rel = relationship.name
        return [f"{override_key(key, rel)}={value!r}" for key, value in self.values.items()]

    def mark(self, log: Path, relationship: RelationshipChoice, seed: str) -> dict[str, Any] | None:
        """Its mark on a trial's log (its run's settings, its own constants on top), or
        None when a robot with its constants does not avoid within the log."""
        options = ReplayOptions(overrides=self.overrides(relationship))
        summary = settings_for(log, options).replay(read_distance_log(log))
        if not summary.avoidances:
            return None
        first = summary.avoidances[0]
        late = max(self.reaction_s + random.Random(seed).gauss(0.0, self.noise_s), 0.0)
        if first.time_s + late > summary.duration_s:
            return None  # the trial was over before it would have marked
        return {
            "frame": first.frame + round(late * FPS),
            "time_s": first.time_s + late,
            "by": "sim-participant",
        }

    def as_record(self, seed: str) -> dict[str, Any]:
        return {
            "values": self.values,
            "reaction_s": self.reaction_s,
            "noise_s": self.noise_s,
            "seed": seed,
        }
