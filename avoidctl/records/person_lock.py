"""One run per person. Two runs with one ``--person`` would each start from the same
strain and the last to end would overwrite what the other left; a ``people forget``
during a run would be undone when it ends. So ``run --person ID`` holds the person's
lock (records/holder_lock.py) from before its briefing until the strain is kept, and
``people forget`` takes it too."""

from __future__ import annotations

from contextlib import AbstractContextManager

from avoidctl.errors import Problem
from avoidctl.records.holder_lock import Holder, holder_lock


def person_lock(person_id: str) -> AbstractContextManager[Holder | None]:
    """The person's lock, for a ``with`` block; held by another: InputError naming it."""
    from avoidctl.config.people import people_dir

    def busy(holder: Holder | None) -> Problem:
        by = "" if holder is None else f" ({holder.described()})"
        return Problem(
            f"{person_id} is in a run{by}: one run per person at a time (the last to end "
            "would overwrite the other's strain); wait for it to end",
            field="--person",
        )

    return holder_lock(people_dir() / f".{person_id}.lock", busy)
