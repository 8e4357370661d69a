"""One runner per participant. Two ``study run`` of one participant at once would both run
its next trial (two complete attempts, overlapping in time, for one position of the
plan), so a run holds the participant's lock (records/holder_lock.py) in the study's
data folder for as long as it runs, taken before the first prompt.

IDs that differ only in case or in the leading zeros of a number (``P01``, ``p01``,
``P1``) are one participant: they share one lock, and a run under another spelling of a
participant already in the data is refused, naming it.
"""

from __future__ import annotations

import re
from contextlib import AbstractContextManager
from pathlib import Path

from avoidctl.errors import Problem
from avoidctl.records.holder_lock import Holder, holder_lock


def identity(participant: str) -> str:
    """What makes two IDs one participant: their letters in any case, their numbers'
    values (``P01`` and ``p1`` are ``p1``)."""
    return re.sub(r"\d+", lambda number: str(int(number.group())), participant).casefold()


def lock_path(data_dir: Path, participant: str) -> Path:
    return data_dir / f".{identity(participant)}.lock"


def participant_lock(data_dir: Path, participant: str) -> AbstractContextManager[Holder | None]:
    """Hold the participant's lock for the ``with`` block; it yields the runner whose lock
    was taken over (it died without releasing it), else None. Another runner holding it
    is the user's error, naming it, at once: nothing waits."""

    def busy(holder: Holder | None) -> Problem:
        by = "" if holder is None else f" ({holder.described()})"
        return Problem(
            f"{participant} is being run by another `avoidctl study run`{by}: one "
            "runner per participant; wait for it to end, or stop it",
            source=str(data_dir.parent),
            field="--participant",
        )

    return holder_lock(lock_path(data_dir, participant), busy)


def spelled_otherwise(data_dir: Path, participant: str) -> str | None:
    """A participant in the data who is ``participant`` under another spelling."""
    if not data_dir.is_dir():
        return None
    key = identity(participant)
    return next(
        (
            folder.name
            for folder in sorted(data_dir.iterdir())
            if folder.is_dir() and folder.name != participant and identity(folder.name) == key
        ),
        None,
    )
