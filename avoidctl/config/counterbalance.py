"""The order in which a participant meets a study's conditions.

Order effects (practice, fatigue, a first strike that colours every later trial) are
spread over the conditions by counterbalancing:

- ``latin_square``: a balanced Latin square (Williams 1949). Row ``r`` is the first row
  ``0, 1, n-1, 2, n-2, ...`` shifted by ``r``: across ``n`` participants each condition
  is once in each position, and for an even ``n`` each condition directly follows each
  other exactly once. For an odd ``n`` no single square can do the latter, so the
  standard two-square construction is used: rows ``n..2n-1`` are rows ``0..n-1``
  reversed; across ``2n`` participants each condition directly follows each other
  exactly twice (and each ``n`` in a row still form a Latin square). Participant ``k``
  (``P01`` is 1) takes row ``(k - 1) mod n`` (even) or ``mod 2n`` (odd).
- ``random``: shuffled with a seed made of the study's seed and the participant's id, so
  a participant's order is the same on every machine and at every resume.
- ``fixed``: the order the conditions are listed in.
"""

from __future__ import annotations

import random
import re
from typing import Literal

Scheme = Literal["latin_square", "random", "fixed"]


def williams_rows(n: int) -> list[list[int]]:
    """The rows of a balanced Latin square of ``n`` conditions: ``n`` rows for even ``n``,
    ``2n`` (the square and its mirror) for odd ``n``."""
    first = [0]
    low, high = 1, n - 1
    while len(first) < n:
        first.append(low)
        low += 1
        if len(first) < n:
            first.append(high)
            high -= 1
    rows = [[(x + r) % n for x in first] for r in range(n)]
    if n % 2:
        rows += [list(reversed(row)) for row in rows]
    return rows


def participant_number(participant: str) -> int | None:
    """The number at the end of a participant id (``P03`` -> 3), None if it has none."""
    found = re.search(r"(\d+)$", participant)
    return int(found.group(1)) if found else None


def order(
    scheme: Scheme, conditions: list[str], participant: str, seed: int = 0
) -> list[str] | None:
    """The participant's order of the conditions; None when ``latin_square`` is asked for a
    participant id that has no number (the square's row is chosen by it)."""
    n = len(conditions)
    if scheme == "fixed":
        return list(conditions)
    if scheme == "random":
        shuffled = list(conditions)
        random.Random(f"{seed}:{participant}").shuffle(shuffled)
        return shuffled
    number = participant_number(participant)
    if number is None:
        return None
    rows = williams_rows(n)
    return [conditions[i] for i in rows[(number - 1) % len(rows)]]


def participant_ids(count: int) -> list[str]:
    """``P01``, ``P02``, ... (three digits from 100 participants on)."""
    width = max(2, len(str(count)))
    return [f"P{k:0{width}d}" for k in range(1, count + 1)]
