"""The trials a fit is made to: a distance log each, and when the robot should have avoided.

A trials table is a CSV with the columns ``log`` (a distance log's path, relative to the
table), ``observed_avoid_s`` (empty: the person never wanted an avoidance), and optionally
``participant`` and ``relationship``. Column names are matched in any case; any other
column is an error, so a misspelt ``participant`` is not silently ignored. Every problem
names the table, its line and the column, and each log is read (and checked) here, once,
so that the fit itself never meets a bad file.
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from avoidctl.errors import InputError, Problem
from avoidctl.records.csvfile import check_width, opened
from avoidctl.records.distance_log import DistanceLog, read_distance_log
from avoidctl.step.names import RelationshipName
from avoidctl.step.rate import FPS, FRAME_S

LOG, OBSERVED, PARTICIPANT, RELATIONSHIP = "log", "observed_avoid_s", "participant", "relationship"
COLUMNS = (LOG, OBSERVED, PARTICIPANT, RELATIONSHIP)
REQUIRED = (LOG, OBSERVED)


@dataclass(frozen=True)
class TrialLog:
    """A distance log read whole (trial logs are short): its readings and its clock."""

    source: DistanceLog
    readings: list[float | None]
    times_s: list[float] | None

    @property
    def path(self) -> Path:
        return self.source.path

    def time_of(self, frame: int) -> float:
        """The time of a frame (from 1) as replay reports it: the log's own ``time_s``
        when it has one, else frame x 0.1 s."""
        return self.times_s[frame - 1] if self.times_s is not None else frame / FPS

    def crossing_times(self, frames: np.ndarray, fractions: np.ndarray) -> np.ndarray:
        """When s crossed the threshold, for first-avoidance ``frames`` (from 1) and how far
        into each frame it did (``crossing_fraction``): that far from the frame before's
        time to the frame's own, on the log's clock. The frame before the first is one
        nominal frame (0.1 s) before it, where the model's s starts at 0."""
        if self.times_s is None:
            at: np.ndarray = frames / FPS
            before = (frames - 1) / FPS
        else:
            clock = np.asarray(self.times_s)
            at = clock[frames - 1]
            before = np.where(frames > 1, clock[np.maximum(frames - 2, 0)], at - FRAME_S)
        crossed: np.ndarray = before + fractions * (at - before)
        return crossed

    @property
    def end_s(self) -> float:
        return self.time_of(len(self.readings))


@dataclass(frozen=True)
class Trial:
    """One approach: its log, the observed first-avoidance time (None: none wanted), who
    approached and as what; ``where`` is the table's file:line (or a study trial's log),
    for messages. A study trial also has the run's ``--set`` values and sensor
    calibration, from its sidecar; a table's log is replayed as a sweep replays it."""

    log: TrialLog
    observed_s: float | None
    participant: str
    relationship: RelationshipName | None
    where: str
    overrides: tuple[str, ...] = ()
    calibration: tuple[float, float] = (1.0, 0.0)


def read_trials(path: Path) -> list[Trial]:
    """Every row of the table, each log read and each value checked; all problems at once."""
    source = str(path)
    problems: list[Problem] = []
    trials: list[Trial] = []
    logs: dict[Path, TrialLog] = {}
    with opened(path) as handle:
        rows = csv.reader(handle)
        header = next(rows, None)
        if header is None:
            raise InputError(
                Problem(f"empty file: expected a header {','.join(REQUIRED)}", source, 1)
            )
        index = _columns(header, source)
        read = [(name, i) for name, i in index.items()]
        for row in rows:
            if not any(cell.strip() for cell in row):
                continue
            line = rows.line_num
            check_width(row, len(header), read, source, line)
            cells = {name: row[i].strip() for name, i in index.items() if i < len(row)}
            try:
                trials.append(_trial(cells, path, line, logs))
            except InputError as exc:
                problems.extend(exc.problems)
    if problems:
        raise InputError(problems)
    if not trials:
        raise InputError(Problem("no trials after the header", source, 2))
    return trials


def _columns(header: Sequence[str], source: str) -> dict[str, int]:
    names = [h.strip().lower() for h in header]
    problems = []
    for i, name in enumerate(names):
        if name not in COLUMNS:
            close = difflib.get_close_matches(name, COLUMNS, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]}?)" if close else ""
            problems.append(
                Problem(
                    f"unknown column{hint}; the columns are {', '.join(COLUMNS)}",
                    source,
                    1,
                    f"column {i + 1} {header[i].strip()!r}",
                )
            )
        elif names.count(name) > 1 and names.index(name) == i:
            problems.append(Problem("given twice: which one to read?", source, 1, name))
    problems += [
        Problem(f"no {name} column: the header must name {', '.join(REQUIRED)}", source, 1)
        for name in REQUIRED
        if name not in names
    ]
    if problems:
        raise InputError(problems)
    return {name: names.index(name) for name in COLUMNS if name in names}


def _trial(cells: dict[str, str], table: Path, line: int, logs: dict[Path, TrialLog]) -> Trial:
    source = str(table)
    where = f"{source}:{line}"
    if not cells[LOG]:
        raise InputError(Problem("empty: expected the path of a distance log", source, line, LOG))
    path = table.parent / cells[LOG]
    log = logs.get(path.resolve())
    if log is None:
        log = logs[path.resolve()] = read_trial_log(path, Problem("", source, line, LOG))
    observed = _observed(cells[OBSERVED], log, source, line)
    relationship = None
    if cells.get(RELATIONSHIP):
        try:
            relationship = RelationshipName(cells[RELATIONSHIP].lower())
        except ValueError:
            names = ", ".join(r.value for r in RelationshipName)
            raise InputError(
                Problem(
                    f"{cells[RELATIONSHIP]!r} is not a relationship: expected {names} "
                    "(or leave it empty for --relationship)",
                    source,
                    line,
                    RELATIONSHIP,
                )
            ) from None
    return Trial(log, observed, cells.get(PARTICIPANT, ""), relationship, where)


def read_trial_log(path: Path, where: Problem) -> TrialLog:
    """The log read whole; its problems follow one at ``where`` saying which log it is."""
    try:
        log = read_distance_log(path)
        return TrialLog(log, log.readings, log.times_s)
    except InputError as exc:
        said = dataclasses.replace(where, message=f"{path} cannot be read as a distance log:")
        raise InputError([said, *exc.problems]) from None


def time_cell(text: str, source: str, line: int, field: str, empty: str) -> float | None:
    """A cell of seconds (>= 0), None when empty; ``empty`` says what an empty one means."""
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < 0:
        raise InputError(
            Problem(
                f"{text!r} is not a time: expected seconds (a number >= 0), or empty {empty}",
                source,
                line,
                field,
            )
        )
    return value


def _observed(text: str, log: TrialLog, source: str, line: int) -> float | None:
    value = time_cell(text, source, line, OBSERVED, "when no avoidance was wanted")
    if value is None:
        return None
    if value > log.end_s:
        raise InputError(
            Problem(
                f"{value:g} s is after the end of its log ({log.end_s:g} s): times are on the "
                "log's own clock (its time_s, else frame x 0.1 s)",
                source,
                line,
                OBSERVED,
            )
        )
    return value


def select(
    trials: list[Trial],
    relationship: RelationshipName | None,
    default: RelationshipName,
    source: str,
) -> tuple[RelationshipName, list[Trial]]:
    """The relationship fitted and its trials: with ``relationship`` given, the rows that
    name it or none; else the one relationship the rows name (``default``, the profile's
    own, when none do). A fit is of one relationship's values: rows naming several
    without --relationship are an error."""
    named = sorted({t.relationship.value for t in trials if t.relationship is not None})
    if relationship is None:
        if len(named) > 1:
            raise InputError(
                Problem(
                    f"the trials are of {', '.join(named)}: fit one relationship at "
                    "a time with --relationship R (the rows of the others are left out)",
                    source,
                    field=RELATIONSHIP,
                )
            )
        relationship = RelationshipName(named[0]) if named else default
    kept = [t for t in trials if t.relationship in (None, relationship)]
    if not kept:
        raise InputError(
            Problem(
                f"no trial is of {relationship.value} (nor leaves its relationship empty)",
                source,
                field=RELATIONSHIP,
            )
        )
    return relationship, kept
