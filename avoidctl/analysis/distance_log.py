"""Distance logs in: any CSV with a header holding ``distance_raw_cm`` or ``distance_cm``.

The column name is matched in any case; raw wins when both are there, so a run's own
frame log replays from what the sensor said. ``time_s`` is optional. A blank cell, or
``none`` (the sketch's no-echo line), is a missing reading; a row too short to hold the
columns read (a torn line) or longer than the header is an error, not a missing reading.
A UTF-8 byte order mark, as spreadsheets write one, is no part of the first column's name.
Every problem names the file and line, so a study's log that cannot be read says where.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from operator import itemgetter
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from avoidctl.analysis.frame_log import FRAME_COLUMNS
from avoidctl.config.csvfile import check_width, opened
from avoidctl.errors import InputError, Problem

_MAX_FIELD = 1 << 16


@dataclass(frozen=True, slots=True)
class DistanceLog:
    """A log's readings (None where missing) and their times when the log has them."""

    path: Path
    column: str
    readings: list[float | None]
    times_s: list[float] | None


def read_distance_log(path: Path) -> DistanceLog:
    csv.field_size_limit(_MAX_FIELD)
    with opened(path) as handle:
        return _parse(handle, path)


def _parse(handle: TextIO, path: Path) -> DistanceLog:
    source = str(path)
    rows = csv.reader(handle)
    header = next(rows, None)
    if header is None:
        raise InputError(
            Problem("empty file: expected a header with distance_cm", source=source, line=1)
        )
    names = [h.strip().lower() for h in header]
    column = next((c for c in ("distance_raw_cm", "distance_cm") if c in names), None)
    if column is None:
        raise InputError(
            Problem(
                f"no distance column: expected 'distance_raw_cm' or 'distance_cm' in the header, "
                f"found {','.join(names)!r} (is it comma-separated?)",
                source=source,
                line=1,
            )
        )
    for name in (column, "time_s"):
        if names.count(name) > 1:
            raise InputError(
                Problem(f"the header names {name} twice: which one to read?", source=source, line=1)
            )
    whole = set(FRAME_COLUMNS) <= set(names)  # a frame log: avoidctl wrote every row whole
    d_index = names.index(column)
    t_index = names.index("time_s") if "time_s" in names else None
    # in a one-column log an empty line is a blank cell: a missing reading (pandas writes
    # NaN so); elsewhere it is no row at all. Empty lines at the very end are not data.
    if len(names) == 1:
        cells = _one_column(handle.read())
        quick = None if cells is None else _numbers(cells, None)
    else:
        quick = _columns(rows, len(names), d_index, t_index, whole)
    if quick is not None:
        return DistanceLog(path, column, *quick)
    # something is off: go again row by row, to say which line it is on (a one-column log
    # reads quickly unless a cell is wrong, so only a log with more columns gets through)
    handle.seek(0)
    rows = csv.reader(handle)
    next(rows)
    readings: list[float | None] = []
    times: list[float] = []
    read = [(column, d_index)] + ([] if t_index is None else [("time_s", t_index)])
    for row in rows:
        line = rows.line_num
        if not row:
            continue
        check_width(row, len(names), read, source, line, whole=whole)
        readings.append(_number(row, d_index, column, source, line, blank_ok=True))
        if t_index is not None:
            t = _number(row, t_index, "time_s", source, line, blank_ok=False)
            assert t is not None
            if times and t <= times[-1]:
                raise InputError(
                    Problem(
                        f"time_s must increase: {t:g} after {times[-1]:g}",
                        source=source,
                        line=line,
                        field="time_s",
                    )
                )
            times.append(t)
    if not readings:
        raise InputError(Problem("no readings after the header", source=source, line=2))
    return DistanceLog(path, column, readings, times if t_index is not None else None)


def _one_column(text: str) -> list[str] | None:
    """The cells of a one-column log after its header, one per line: split as plain lines
    when nothing in it is quoted (several times quicker than the csv module), and
    without the empty lines at the end; None when a row has more than one field (a line
    with a comma fails float() in the plain split, and so is found row by row too)."""
    if '"' in text or text.count("\r") != text.count("\r\n"):  # quotes, or \r alone
        rows = list(csv.reader(io.StringIO(text, newline="")))
        if any(len(row) > 1 for row in rows):
            return None
        cells = [row[0] if row else "" for row in rows]
    else:  # a \r before \n stays on its cell: float() and strip() take it as space
        cells = text.split("\n")
    while cells and not cells[-1].strip():
        cells.pop()
    return cells


def _columns(
    rows: Iterator[list[str]], width: int, d_index: int, t_index: int | None, whole: bool
) -> tuple[list[float | None], list[float] | None] | None:
    """The readings (and times) of a log with more columns when every row has them and
    no row has more fields than the header's ``width`` (with ``whole``, exactly that
    many); None when any row does not."""
    get = itemgetter(d_index) if t_index is None else itemgetter(d_index, t_index)
    least = width if whole else 0

    def cells_of(row: list[str]) -> Any:
        if not least <= len(row) <= width:  # for the row-by-row reading to name
            raise IndexError
        return get(row)

    picked = map(cells_of, filter(None, rows))  # not the empty lines
    try:
        if t_index is None:
            return _numbers(list(picked), None)
        cells, time_cells = zip(*picked, strict=True)
    except (IndexError, ValueError):
        return None
    return _numbers(cells, time_cells)


def _numbers(
    cells: Sequence[str], time_cells: Sequence[str] | None
) -> tuple[list[float | None], list[float] | None] | None:
    """The readings and times when every cell holds what it should, at C speed (a
    million rows in a fraction of a second); None when any does not, so that the
    row-by-row reading says which line it is."""
    try:
        times = None if time_cells is None else list(map(float, time_cells))
    except ValueError:
        return None
    try:
        readings: list[float | None] = list(map(float, cells))
    except ValueError:
        try:
            readings = [None if c.strip().lower() in MISSING else float(c) for c in cells]
        except ValueError:
            return None
    missing = readings.count(None)
    if not readings or (~np.isfinite(np.array(readings, dtype=float))).sum() != missing:
        return None
    if times is not None:
        stamps = np.array(times)
        if not np.isfinite(stamps).all() or (np.diff(stamps) <= 0).any():
            return None
    return readings, times


MISSING = ("", "none")


def _number(
    row: Sequence[str], index: int, column: str, source: str, line: int, *, blank_ok: bool
) -> float | None:
    cell = row[index].strip()  # check_width saw that the row holds it
    if not cell or (blank_ok and cell.lower() == "none"):
        if blank_ok:
            return None
        raise InputError(
            Problem("expected a number, got a blank cell", source=source, line=line, field=column)
        )
    try:
        value = float(cell)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        shown = cell if len(cell) <= 40 else cell[:40] + "..."
        raise InputError(
            Problem(
                f"expected a finite number, got {shown!r}", source=source, line=line, field=column
            )
        )
    return value
