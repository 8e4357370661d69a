"""The long-term strain each person left, remembered between runs (``run --person ID``).

The paper's Future Work asks for "personal adaptation to handle variability": a person
who kept a hand near the robot's limit in one run starts the next with that strain,
decayed for the wall time since at the profile's half-life. One small JSON file per
person in the user data folder (``AVOIDCTL_DATA_DIR`` overrides it), written whole or
not at all. IDs only (letters, digits, ``-`` and ``_``): a study's participant codes, no
names, so the folder holds nothing that says who anyone is.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

from avoidctl.config import library
from avoidctl.config.input_files import read_input
from avoidctl.errors import InputError, Problem

ID_PATTERN = re.compile(r"[A-Za-z0-9_-]{1,64}")


@dataclass(frozen=True, slots=True)
class Person:
    """What is kept of one person: their strain when their last run ended, and when."""

    id: str
    strain: float  # seconds near the threshold, as the last run left it
    updated_at: str  # ISO 8601, UTC: when that run ended
    half_life_s: float  # the half-life that run's profile had
    runs: int

    def strain_at(self, now: datetime, half_life_s: float | None = None) -> float:
        """The strain decayed for the time since ``updated_at`` (at ``half_life_s``, else
        the one it was saved with)."""
        elapsed = max((now - datetime.fromisoformat(self.updated_at)).total_seconds(), 0.0)
        return float(self.strain * 0.5 ** (elapsed / (half_life_s or self.half_life_s)))


def people_dir() -> Path:
    return library.data_dir() / "people"


def check_id(person_id: str, option: str = "--person") -> str:
    if not ID_PATTERN.fullmatch(person_id):
        raise InputError(
            Problem(
                f"{person_id!r} is not a person ID: use 1-64 letters, digits, '-' or '_' "
                "(a participant code such as P03, never a name)",
                field=option,
            )
        )
    return person_id


def _path(person_id: str) -> Path:
    return people_dir() / f"{check_id(person_id, 'ID')}.json"


def find(person_id: str) -> Person | None:
    """The person's record, or None for someone not seen before."""
    path = _path(person_id)
    if not path.exists():
        return None
    try:
        person = _checked(json.loads(read_input(path, "record")))
    except (OSError, ValueError) as exc:
        raise InputError(
            Problem(
                f"cannot read this person's record ({exc}); `avoidctl people forget "
                f"{person_id}` removes it",
                source=str(path),
            )
        ) from None
    return person


def _checked(data: object) -> Person:
    """A record's fields, each of its type and range (a file edited by hand or damaged:
    ValueError naming the field, never a TypeError or OverflowError later)."""
    if not isinstance(data, dict) or set(data) != set(Person.__slots__):
        raise ValueError(f"expected an object with {', '.join(Person.__slots__)}")
    for key in ("strain", "half_life_s"):
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{key}: expected a number, got {json.dumps(value)[:40]}")
        if not (abs(value) < 1e300 and math.isfinite(value) and value >= 0):
            raise ValueError(f"{key}: expected a finite number >= 0, got {str(value)[:40]}")
    if data["half_life_s"] == 0:
        raise ValueError("half_life_s: expected a number > 0")
    runs, updated = data["runs"], data["updated_at"]
    if isinstance(runs, bool) or not isinstance(runs, int) or not 0 <= runs < 10**9:
        raise ValueError(f"runs: expected a whole count, got {json.dumps(runs)[:40]}")
    if not isinstance(updated, str) or not isinstance(data["id"], str):
        raise ValueError("id and updated_at: expected text")
    when = datetime.fromisoformat(updated)  # ValueError names what it could not read
    if when.tzinfo is None:
        raise ValueError(f"updated_at: {updated!r} has no time zone (expected UTC, +00:00)")
    return Person(data["id"], float(data["strain"]), updated, float(data["half_life_s"]), runs)


def save(person_id: str, strain: float, half_life_s: float, now: datetime) -> Person:
    """Write the person's record whole (a temporary file renamed over the old one)."""
    before = find(person_id)
    person = Person(
        person_id,
        strain,
        now.astimezone(UTC).isoformat(),
        half_life_s,
        (before.runs if before else 0) + 1,
    )
    folder = people_dir()
    folder.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=folder, prefix=f".{person_id}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            json.dump(asdict(person), out, indent=2)
            out.write("\n")
            out.flush()
            os.fsync(out.fileno())
        os.replace(temporary, _path(person_id))
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return person


def everyone() -> list[Person]:
    folder = people_dir()
    if not folder.is_dir():
        return []
    ids = [path.stem for path in sorted(folder.glob("*.json")) if ID_PATTERN.fullmatch(path.stem)]
    found = [find(person_id) for person_id in ids]
    return [p for p in found if p is not None]


def forget(person_id: str) -> bool:
    """Remove the person's record; False when there was none."""
    path = _path(person_id)
    if not path.exists():
        return False
    path.unlink()
    return True
