"""CSV files: distance logs in, frame logs out.

A distance log is any CSV with a header holding ``distance_raw_cm`` or ``distance_cm``
(in any case; raw wins when both are there, so a run's own frame log replays from what
the sensor said) and optionally ``time_s``. A blank cell, or ``none`` (the sketch's
no-echo line), is a missing reading. The frame log is
what run and replay write, one row per frame, floats printed so they read back exactly.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from avoidctl.envelope import Command
from avoidctl.errors import InputError, Problem
from avoidctl.model import Frame

FRAME_COLUMNS = (
    "frame",
    "time_s",
    "distance_raw_cm",
    "distance_cm",
    "n",
    "s",
    "phase",
    "motion",
    "intensity",
    "event",
    *(f"target_j{j}" for j in range(1, 7)),
    "speed",
)

_MAX_FIELD = 1 << 16


@dataclass(frozen=True, slots=True)
class DistanceLog:
    """A log's readings (None where missing) and their times when the log has them."""

    path: Path
    column: str
    readings: list[float | None]
    times_s: list[float] | None


def read_distance_log(path: Path) -> DistanceLog:
    source = str(path)
    try:
        handle = path.open(newline="", encoding="utf-8")
    except FileNotFoundError:
        raise InputError(Problem("file not found", source=source)) from None
    except OSError as exc:
        raise InputError(Problem(f"cannot read: {exc.strerror}", source=source)) from None
    csv.field_size_limit(_MAX_FIELD)
    with handle:
        try:
            return _parse(handle, path)
        except UnicodeDecodeError:
            raise InputError(
                Problem("not a text CSV file (undecodable bytes)", source=source)
            ) from None
        except csv.Error as exc:
            raise InputError(Problem(f"broken CSV: {exc}", source=source)) from None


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
    d_index = names.index(column)
    t_index = names.index("time_s") if "time_s" in names else None
    readings: list[float | None] = []
    times: list[float] = []
    for row in rows:
        line = rows.line_num
        if not row:
            continue
        readings.append(_number(row, d_index, column, source, line, blank_ok=True))
        if t_index is not None:
            t = _number(row, t_index, "time_s", source, line, blank_ok=False)
            assert t is not None
            times.append(t)
    if not readings:
        raise InputError(Problem("no readings after the header", source=source, line=2))
    return DistanceLog(path, column, readings, times if t_index is not None else None)


def _number(
    row: Sequence[str], index: int, column: str, source: str, line: int, *, blank_ok: bool
) -> float | None:
    cell = row[index].strip() if index < len(row) else ""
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


def _cell(value: float | None) -> str:
    return "" if value is None else repr(value)


def frame_row(time_s: float, f: Frame, command: Command) -> list[str]:
    """One frame as CSV cells: floats as repr, so n and s read back bit for bit."""
    return [
        str(f.frame),
        repr(time_s),
        _cell(f.distance_raw_cm),
        repr(f.distance_cm),
        repr(f.n),
        repr(f.s),
        f.phase.value,
        f.motion,
        repr(f.intensity),
        f.event,
        *(repr(x) for x in command.target),
        str(command.speed),
    ]


class FrameWriter:
    """Writes the frame CSV; with ``flush_each`` every frame is on disk once written."""

    def __init__(self, path: Path, *, flush_each: bool = False) -> None:
        self.path = path
        self._flush_each = flush_each
        self._handle = path.open("w", newline="", encoding="utf-8")
        self._csv = csv.writer(self._handle, lineterminator="\n")
        self._csv.writerow(FRAME_COLUMNS)

    def write(self, cells: list[str]) -> None:
        self._csv.writerow(cells)
        if self._flush_each:
            self._handle.flush()

    def close(self) -> None:
        self._handle.close()

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_frames(path: Path) -> Iterator[dict[str, str]]:
    """The rows of a frame CSV as dicts (for tools and tests that compare logs)."""
    with path.open(newline="", encoding="utf-8") as handle:
        yield from csv.DictReader(handle)
