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
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn, TextIO

import numpy as np

from avoidctl.errors import InputError, Problem
from avoidctl.records.csvfile import check_width, opened
from avoidctl.records.frame_log import is_frame_log, torn_end, torn_note, whole_lines
from avoidctl.records.log_blocks import MAX_FIELD, Layout, audience_counts, parsed_blocks
from avoidctl.step.names import MAX_AUDIENCE

BLOCK_ROWS = 1 << 16  # rows read at a time: memory bounded however long the log


@dataclass(frozen=True, slots=True)
class Block:
    """Consecutive readings of a log (NaN where missing), and their times and audience
    when it has them; ``each``: each sensor's raw reading (rows x sensors, NaN missing)
    when the readings are several sensors' fused (avoidctl.records.sensor_log). Arrays,
    as the step takes them: a block is converted once, where it is parsed."""

    readings: np.ndarray
    times_s: np.ndarray | None
    audience: np.ndarray | None = None
    each: np.ndarray | None = None


@dataclass(frozen=True)
class DistanceLog:
    """A log whose header has been read: ``blocks`` streams its rows, so a log of any
    length goes through replay and sweep in bounded memory. A problem further down the
    file is found when its block is read; ``readings`` and ``times_s`` read it whole
    (for short logs: a scene, a test)."""

    path: Path
    column: str
    _layout: Layout
    torn_line: int | None = None  # a frame log's last row, cut as it was written: left out

    @property
    def note(self) -> str | None:
        """What of the log is not used, and why (a frame log's torn last row)."""
        return None if self.torn_line is None else f"{self.path}: {torn_note(self.torn_line)}"

    def used_lines(self, handle: TextIO) -> Iterator[str]:
        """The handle's lines that are used (``whole_lines`` when the last is torn)."""
        return handle if self.torn_line is None else whole_lines(handle)

    def blocks(self, size: int | None = None) -> Iterator[Block]:
        """The rows ``size`` (default BLOCK_ROWS) at a time; an InputError naming the line
        of the first row that is not right, when its block is reached."""
        size = size or BLOCK_ROWS
        layout = self._layout
        last_time: float | None = None
        empty = True
        with opened(self.path, "log") as handle:
            next(csv.reader(handle))  # the header, checked before
            for quick in parsed_blocks(self.used_lines(handle), size, layout):
                if quick is None:
                    self._raise_first_problem()
                readings, times, audience = quick
                if len(readings) == 0:
                    continue
                if times is not None and last_time is not None and times[0] <= last_time:
                    self._raise_first_problem()
                empty = False
                last_time = None if times is None else float(times[-1])
                yield Block(readings, times, audience)
        if empty:
            raise InputError(Problem("no readings after the header", source=str(self.path), line=2))

    @functools.cached_property
    def _whole(self) -> Block:
        blocks = list(self.blocks())
        readings = np.concatenate([b.readings for b in blocks])
        audience = None
        if self._layout.a_index is not None:
            audience = np.concatenate([b.audience for b in blocks if b.audience is not None])
        if self._layout.t_index is None:
            return Block(readings, None, audience)
        return Block(readings, np.concatenate([b.times_s for b in blocks]), audience)

    @property
    def readings(self) -> list[float | None]:
        """Every reading, None where missing (a short log read whole: a scene, a trial)."""
        return [None if math.isnan(r) else r for r in self._whole.readings.tolist()]

    @property
    def times_s(self) -> list[float] | None:
        times = self._whole.times_s
        return None if times is None else times.tolist()

    def _raise_first_problem(self) -> NoReturn:
        """Something in a block is off: go again row by row from the top, to say which
        line it is on (slow, and only ever on the way to an error)."""
        with opened(self.path, "log") as handle:
            _row_by_row(self.used_lines(handle), self.path, self.column, self._layout)
        raise AssertionError(f"{self.path}: a block was refused, yet every row reads")


def read_distance_log(path: Path) -> DistanceLog:
    """The log at ``path`` with its header checked; its rows are read as they are used."""
    csv.field_size_limit(MAX_FIELD)
    with opened(path, "log") as handle:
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
    layout = Layout(
        width=len(names),
        d_index=names.index(column),
        t_index=names.index("time_s") if "time_s" in names else None,
        whole=is_frame_log(names),
        a_index=names.index("audience") if "audience" in names else None,
    )
    return DistanceLog(path, column, layout, torn_end(path) if layout.whole else None)


def _row_by_row(handle: Iterator[str], path: Path, column: str, layout: Layout) -> None:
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
        if layout.a_index is not None and audience_counts([row[layout.a_index]]) is None:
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
                        f"time_s must increase: {t:.15g} after {last:.15g}",
                        source=source,
                        line=line,
                        field="time_s",
                    )
                )
            last = t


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
