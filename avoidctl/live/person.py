"""``run --person ID``: the run starts from the strain that person left (decayed for the
time since) and leaves its own for the next; the sidecar records the start, so a replay
of the log starts from it and computes the very frames the run did."""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

from avoidctl.config import people
from avoidctl.config.pipeline import Pipeline
from avoidctl.errors import InputError, Problem
from avoidctl.records.person_lock import person_lock


@dataclass(frozen=True, slots=True)
class Memory:
    person_id: str
    start_strain: float
    half_life_s: float
    seen_before: bool
    lock: contextlib.ExitStack = field(compare=False)  # the person's, held for the run

    def as_record(self) -> dict[str, Any]:
        """The sidecar's ``person``: who, and the strain the run started from."""
        return {"id": self.person_id, "start_strain": self.start_strain}

    def describe(self) -> str:
        """A line for the briefing: whose strain this run starts from."""
        if not self.seen_before:
            return f"Person {self.person_id}: first run; the strain starts at 0."
        return (
            f"Person {self.person_id}: starts from {self.start_strain:.1f} s of strain "
            "(their last run's, decayed for the time since)."
        )

    def keep(self, end_strain: float) -> None:
        people.save(self.person_id, end_strain, self.half_life_s, datetime.now(UTC))

    def release(self) -> None:
        """Let the next run (or a forget) have the person."""
        self.lock.close()


def recall(person_id: str | None, pipeline: Pipeline) -> Memory | None:
    """The person's memory for this run, or None without --person. Refused when the
    profile's long_term is off: there would be no strain to carry, and saving none would
    erase what the person's earlier runs left."""
    if person_id is None:
        return None
    people.check_id(person_id)
    long_term = pipeline.setup.loaded.profile.long_term
    if not long_term.enabled:
        raise InputError(
            Problem(
                f"profile {pipeline.setup.loaded.profile.name} has long_term off, so there is "
                "no strain to remember: add --set long_term.enabled=true (in a study: "
                "set: [long_term.enabled=true] in its study.yaml)",
                field="--person",
            )
        )
    lock = contextlib.ExitStack()
    lock.enter_context(person_lock(person_id))  # a second run of the person: refused
    try:
        found = people.find(person_id)  # read under the lock: what the last run kept
    except BaseException:
        lock.close()
        raise
    now = datetime.now(UTC)
    start = 0.0 if found is None else found.strain_at(now, long_term.half_life_s)
    return Memory(person_id, start, long_term.half_life_s, found is not None, lock)
