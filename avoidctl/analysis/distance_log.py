"""Distance logs in: any CSV with a header holding ``distance_raw_cm`` or ``distance_cm``.

The column name is matched in any case; raw wins when both are there, so a run's own
frame log replays from what the sensor said. ``time_s`` is optional. A blank cell, or
``none`` (the sketch's no-echo line), is a missing reading. ``audience`` is optional
too: how many people watch at each frame, a whole number (honne and tatemae). A row
too short to hold the columns read (a torn line) or longer than the header is an error,
not a missing reading.
A UTF-8 byte order mark, as spreadsheets write one, is no part of the first column's name.
Every problem names the file and line, so a study's log that cannot be read says where.
"""

from __future__ import annotations

import csv
import functools
import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from operator import itemgetter
from pathlib import Path
from typing import Any, NoReturn, TextIO

import numpy as np

from avoidctl.analysis.frame_log import is_frame_log
from avoidctl.config.csvfile import check_width, opened
from avoidctl.errors import InputError, Problem
from avoidctl.step.names import MAX_AUDIENCE

_MAX_FIELD = 1 << 16


BLOCK_ROWS = 1 << 16  # rows read at a time: memory bounded however long the log


@dataclass(frozen=True, slots=True)
class Block:
    """Consecutive readings of a log (None where missing), and their times and audience
    when it has them; ``each``: each sensor's raw reading (rows x sensors, NaN missing)
    when the readings are several sensors' fused (avoidctl.analysis.sensor_log)."""

    readings: list[float | None]
    times_s: list[float] | None
    audience: np.ndarray | None = None
    each: np.ndarray | None = None


@dataclass(frozen=True, slots=True)
class _Layout:
    width: int
    d_index: int
    t_index: int | None
    whole: bool  # a frame log: avoidctl wrote every row whole
    a_index: int | None = None


@dataclass(frozen=True)
class DistanceLog:
    """A log whose header has been read: ``blocks`` streams its rows, so a log of any
    length goes through replay and sweep in bounded memory. A problem further down the
    file is found when its block is read; ``readings`` and ``times_s`` read it whole
    (for short logs: a scene, a test)."""

    path: Path
    column: str
    _layout: _Layout

    def blocks(self, size: int | None = None) -> Iterator[Block]:
        """The rows ``size`` (default BLOCK_ROWS) at a time; an InputError naming the line
        of the first row that is not right, when its block is reached."""
        size = size or BLOCK_ROWS
        layout = self._layout
        last_time: float | None = None
        empty = True
        with opened(self.path) as handle:
            next(csv.reader(handle))  # the header, checked before
            parsed = (
                map(lambda cells: _numbers(cells, None), _cells(handle, size))
                if layout.width == 1
                else _parsed_rows(handle, size, layout)
            )
            for quick in parsed:
                if quick is None:
                    self._raise_first_problem()
                readings, times, audience = quick
                if times and last_time is not None and times[0] <= last_time:
                    self._raise_first_problem()
                if readings:
                    empty = False
                    last_time = times[-1] if times else None
                    yield Block(readings, times, audience)
        if empty:
            raise InputError(Problem("no readings after the header", source=str(self.path), line=2))

    @functools.cached_property
    def _whole(self) -> Block:
        blocks = list(self.blocks())
        readings = [r for b in blocks for r in b.readings]
        audience = None
        if self._layout.a_index is not None:
            audience = np.concatenate([b.audience for b in blocks if b.audience is not None])
        if self._layout.t_index is None:
            return Block(readings, None, audience)
        return Block(readings, [t for b in blocks for t in b.times_s or ()], audience)

    @property
    def readings(self) -> list[float | None]:
        return self._whole.readings

    @property
    def times_s(self) -> list[float] | None:
        return self._whole.times_s

    def _raise_first_problem(self) -> NoReturn:
        """Something in a block is off: go again row by row from the top, to say which
        line it is on (slow, and only ever on the way to an error)."""
        with opened(self.path) as handle:
            _row_by_row(handle, self.path, self.column, self._layout)
        raise AssertionError(f"{self.path}: a block was refused, yet every row reads")


def read_distance_log(path: Path) -> DistanceLog:
    """The log at ``path`` with its header checked; its rows are read as they are used."""
    csv.field_size_limit(_MAX_FIELD)
    with opened(path) as handle:
        return _header(handle, path)


def _header(handle: TextIO, path: Path) -> DistanceLog:
    source = str(path)
    header = next(csv.reader(handle), None)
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
    for name in (column, "time_s", "audience"):
        if names.count(name) > 1:
            raise InputError(
                Problem(f"the header names {name} twice: which one to read?", source=source, line=1)
            )
    layout = _Layout(
        width=len(names),
        d_index=names.index(column),
        t_index=names.index("time_s") if "time_s" in names else None,
        whole=is_frame_log(names),
        a_index=names.index("audience") if "audience" in names else None,
    )
    return DistanceLog(path, column, layout)


def _row_by_row(handle: TextIO, path: Path, column: str, layout: _Layout) -> None:
    """Every row checked in turn: an InputError at the first that is not right."""
    source = str(path)
    rows = csv.reader(handle)
    next(rows)
    read = [(column, layout.d_index)]
    if layout.t_index is not None:
        read.append(("time_s", layout.t_index))
    if layout.a_index is not None:
        read.append(("audience", layout.a_index))
    last: float | None = None
    for row in rows:
        line = rows.line_num
        if not row:
            continue
        check_width(row, layout.width, read, source, line, whole=layout.whole)
        _number(row, layout.d_index, column, source, line, blank_ok=True)
        if layout.a_index is not None and _audience([row[layout.a_index]]) is None:
            raise InputError(
                Problem(
                    f"expected how many people watch, a whole number 0-{MAX_AUDIENCE}, "
                    f"got {row[layout.a_index].strip()[:40]!r}",
                    source=source,
                    line=line,
                    field="audience",
                )
            )
        if layout.t_index is not None:
            t = _number(row, layout.t_index, "time_s", source, line, blank_ok=False)
            assert t is not None
            if last is not None and t <= last:
                raise InputError(
                    Problem(
                        f"time_s must increase: {t:g} after {last:g}",
                        source=source,
                        line=line,
                        field="time_s",
                    )
                )
            last = t


def _cells(handle: TextIO, size: int) -> Iterator[list[str]]:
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


Parsed = tuple[list[float | None], list[float] | None, np.ndarray | None] | None


def _parsed_rows(handle: TextIO, size: int, layout: _Layout) -> Iterator[Parsed]:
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


def _split(lines: list[str], joined: str, layout: _Layout) -> Parsed:
    """Unquoted lines into their cells at C speed when every line has the header's width
    and no cell could pass the csv module's field limit; else (an empty line, a short
    or long row) the csv module's rows, which ``_columns`` checks as it always did. The
    line end stays on each row's last cell, which float() and the missing-cell test
    ignore as the csv module's parse would have removed it. ``joined``: the lines joined
    by commas."""
    width = layout.width
    commas = list(map(str.count, lines, itertools.repeat(",")))
    if commas.count(width - 1) != len(lines) or max(map(len, lines)) >= _MAX_FIELD:
        return _columns(list(csv.reader(lines)), layout)
    cells = joined.split(",")
    times = None if layout.t_index is None else cells[layout.t_index :: width]
    audience = None if layout.a_index is None else cells[layout.a_index :: width]
    return _numbers(cells[layout.d_index :: width], times, audience)


def _columns(rows: list[list[str]], layout: _Layout) -> Parsed:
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
        return [], None if layout.t_index is None else [], None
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
        times = None if time_cells is None else list(map(float, time_cells))
    except ValueError:
        return None
    audience = None if audience_cells is None else _audience(audience_cells)
    if audience_cells is not None and audience is None:
        return None
    readings = _readings(cells)
    if readings is None:
        return None
    if not readings:
        return readings, times, audience
    missing = readings.count(None)
    if (~np.isfinite(np.array(readings, dtype=float))).sum() != missing:
        return None
    if times is not None:
        stamps = np.array(times)
        if not np.isfinite(stamps).all() or (np.diff(stamps) <= 0).any():
            return None
    return readings, times, audience


def _audience(cells: Sequence[str]) -> np.ndarray | None:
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


def _readings(cells: Sequence[str]) -> list[float | None] | None:
    """float() of every cell at C speed, None for a missing one; None when a cell is
    neither. ``extend`` keeps the numbers it had parsed when a cell fails, so each
    missing cell costs one exception and the cells between missing ones stay on the
    fast path: a blank cell does not put the whole column on a per-cell loop."""
    readings: list[float | None] = []
    rest = iter(cells)
    while True:
        try:
            readings.extend(map(float, rest))
        except ValueError:
            at = len(readings)  # the cell float() refused
            if at >= len(cells) or cells[at].strip().lower() not in MISSING:
                return None
            readings.append(None)
            continue
        return readings if len(readings) == len(cells) else None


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
