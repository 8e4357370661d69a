"""A distance log's rows parsed a block at a time at C speed: the cells of many rows
split and converted at once, into the arrays the step takes. A block in which anything
is off (a torn row, a cell that is no number) comes out as None rather than an error:
avoidctl.records.distance_log then reads the file row by row to say which line it is,
so the quick path never has to know how to word a problem."""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from operator import itemgetter
from typing import Any

import numpy as np

from avoidctl.step.names import MAX_AUDIENCE

MAX_FIELD = 1 << 16  # the csv module's field limit, as the row-by-row reading sets it


@dataclass(frozen=True, slots=True)
class Layout:
    """Where a log's columns are (from its header), and how whole its rows must be."""

    width: int
    d_index: int
    t_index: int | None
    whole: bool  # a frame log: avoidctl wrote every row whole
    a_index: int | None = None


Parsed = tuple[np.ndarray, np.ndarray | None, np.ndarray | None] | None
"""(readings with NaN missing, times, audience) of a block, or None: something is off."""


def parsed_blocks(handle: Iterator[str], size: int, layout: Layout) -> Iterator[Parsed]:
    """The rows after the header, ``size`` at a time, parsed."""
    if layout.width == 1:
        return (_numbers(cells, None) for cells in _cells(handle, size))
    return _parsed_rows(handle, size, layout)


def _cells(handle: Iterator[str], size: int) -> Iterator[list[str]]:
    """The cells of a one-column log after its header, ``size`` lines at a time, without
    the empty lines at its end (an empty line before more data is a blank cell: pandas
    writes NaN so). Plain lines while nothing is quoted (several times quicker than the
    csv module); from a quote on, the csv module's rows, a row of more than one field
    joined back with its commas so that it fails float() and is found row by row."""
    blanks: list[str] = []  # empty lines that may be the file's end
    while lines := list(itertools.islice(handle, size)):
        if '"' in "".join(lines):
            rows = csv.reader(itertools.chain(lines, handle))
            quoted = (",".join(row) for row in rows)
            while lines := list(itertools.islice(quoted, size)):
                blanks, chunk = _held_back(blanks, lines)
                yield chunk
            return
        blanks, chunk = _held_back(blanks, lines)
        yield chunk


def _held_back(blanks: list[str], lines: list[str]) -> tuple[list[str], list[str]]:
    """(the empty lines at the chunk's end, the chunk before them with the empty lines held
    back from the chunk before it)."""
    end = len(lines)
    while end and not lines[end - 1].strip():
        end -= 1
    return lines[end:], blanks + lines[:end]


def _parsed_rows(handle: Iterator[str], size: int, layout: Layout) -> Iterator[Parsed]:
    """The readings (and times) of a log with more columns, ``size`` lines at a time:
    plain lines split at their commas while nothing is quoted (as ``_cells`` does for one
    column), the csv module's rows from a quote on (a quoted cell may hold a line break)."""
    while lines := list(itertools.islice(handle, size)):
        joined = ",".join(lines)
        if '"' in joined:
            rows = csv.reader(itertools.chain(lines, handle))
            while chunk := list(itertools.islice(rows, size)):
                yield _columns(chunk, layout)
            return
        yield _split(lines, joined, layout)


def _split(lines: list[str], joined: str, layout: Layout) -> Parsed:
    """Unquoted lines into their cells at C speed when every line has the header's width
    and no cell could pass the csv module's field limit; else (an empty line, a short
    or long row) the csv module's rows, which ``_columns`` checks as it always did. The
    line end stays on each row's last cell, which float() and the missing-cell test
    ignore as the csv module's parse would have removed it. ``joined``: the lines joined
    by commas.

    Every line has the header's width exactly when there are width cells a line and
    every line feed falls in a width-th cell, each line but the file's last ending in
    one: a cell lies within one line (the joining comma ends it), so each line then ends
    at a multiple of width cells, and width cells a line is the only way to add up.
    C-speed counts, not a count per line."""
    width = layout.width
    cells = joined.split(",")
    ends = joined.count("\n")
    if (
        len(cells) != width * len(lines)
        or ends != len(lines) - (not lines[-1].endswith("\n"))
        or "".join(cells[width - 1 :: width]).count("\n") != ends
        or max(map(len, lines)) >= MAX_FIELD
    ):
        return _columns(list(csv.reader(lines)), layout)
    times = None if layout.t_index is None else cells[layout.t_index :: width]
    audience = None if layout.a_index is None else cells[layout.a_index :: width]
    return _numbers(cells[layout.d_index :: width], times, audience)


def _columns(rows: list[list[str]], layout: Layout) -> Parsed:
    """The readings (and times, and audience) of rows of a log with more columns when
    every row has them and no row has more fields than the header's width (for a frame
    log, exactly that many); None when any row does not."""
    width = layout.width
    optional = [i for i in (layout.t_index, layout.a_index) if i is not None]
    get = itemgetter(layout.d_index, *optional)
    least = width if layout.whole else 0

    def cells_of(row: list[str]) -> Any:
        if not least <= len(row) <= width:  # for the row-by-row reading to name
            raise IndexError
        return get(row)

    picked = map(cells_of, filter(None, rows))  # not the empty lines
    try:
        if not optional:
            return _numbers(list(picked), None)
        columns = list(zip(*picked, strict=True))
    except (IndexError, ValueError):
        return None
    if not columns:
        return _numbers([], None if layout.t_index is None else [])
    rest = iter(columns[1:])
    times = next(rest) if layout.t_index is not None else None
    audience = next(rest) if layout.a_index is not None else None
    return _numbers(columns[0], times, audience)


def _numbers(
    cells: Sequence[str],
    time_cells: Sequence[str] | None,
    audience_cells: Sequence[str] | None = None,
) -> Parsed:
    """The readings, times and audience when every cell holds what it should, at C speed
    (a million rows in a fraction of a second); None when any does not, so that the
    row-by-row reading says which line it is."""
    try:
        times = (
            None
            if time_cells is None
            else np.fromiter(map(float, time_cells), float, len(time_cells))
        )
    except ValueError:
        return None
    audience = None if audience_cells is None else audience_counts(audience_cells)
    if audience_cells is not None and audience is None:
        return None
    parsed = _readings(cells)
    if parsed is None:
        return None
    readings, missing = parsed
    if (~np.isfinite(readings)).sum() != missing:  # a cell "nan" or "inf"
        return None
    if times is not None and (not np.isfinite(times).all() or (np.diff(times) <= 0).any()):
        return None
    return readings, times, audience


def audience_counts(cells: Sequence[str]) -> np.ndarray | None:
    """Each cell as a whole number of people from 0 to MAX_AUDIENCE, or None when one is
    not (a blank, a fraction, a negative count)."""
    try:
        counts = np.array(list(map(int, cells)), dtype=np.int64)
    except (ValueError, OverflowError):
        return None
    if len(counts) and (counts.min() < 0 or counts.max() > MAX_AUDIENCE):
        return None
    return counts


MISSING = ("", "none")


def _readings(cells: Sequence[str]) -> tuple[np.ndarray, int] | None:
    """float() of every cell at C speed, NaN for a missing one, and how many were
    missing; None when a cell is neither. ``extend`` keeps the numbers it had parsed when
    a cell fails, so each missing cell costs one exception and the cells between missing
    ones stay on the fast path: a blank cell does not put the whole column on a per-cell
    loop."""
    readings: list[float] = []
    rest = iter(cells)
    missing = 0
    while True:
        try:
            readings.extend(map(float, rest))
        except ValueError:
            at = len(readings)  # the cell float() refused
            if at >= len(cells) or cells[at].strip().lower() not in MISSING:
                return None
            readings.append(math.nan)
            missing += 1
            continue
        if len(readings) != len(cells):
            return None
        return np.array(readings), missing
