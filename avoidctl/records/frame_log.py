"""Frame logs out: what run and replay write, one row per frame, floats printed so they
read back exactly (the shortest text that does: ``2.5e-05`` is written ``0.000025``).

A frame log is itself a distance log (its ``distance_raw_cm`` column), so it replays.
"""

from __future__ import annotations

import contextlib
import csv
import os
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from operator import itemgetter
from pathlib import Path
from typing import BinaryIO

import numpy as np
import orjson

from avoidctl.config.input_files import check_input
from avoidctl.errors import InputError, Problem
from avoidctl.step.envelope import Commands
from avoidctl.step.model import PHASES, Frames
from avoidctl.step.phases import event_of

# Columns added since the first frame logs, last in each row: a log without them is
# still a frame log (it reads, and replays, as it always did). ``phase``, ``motion``,
# ``intensity`` and ``event`` are what the robot showed, ``felt_*`` what it felt.
ADDED_COLUMNS = (
    "approach_cm_s",
    "audience",
    "felt_phase",
    "felt_intensity",
    "strain",
    "tolerance_eff",
)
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
    *ADDED_COLUMNS,
)


def frame_columns(sensors: int | None = None) -> tuple[str, ...]:
    """A frame log's header: with a profile's ``sensors`` (that many), each one's raw
    reading last, after the fused ``distance_raw_cm``; for one sensor, FRAME_COLUMNS."""
    each = () if sensors is None else (f"distance_raw_cm_{k}" for k in range(1, sensors + 1))
    return (*FRAME_COLUMNS, *each)


def is_frame_log(names: list[str]) -> bool:
    """A header avoidctl wrote, at this version or an earlier one."""
    return set(FRAME_COLUMNS) - set(ADDED_COLUMNS) <= set(names)


def _cells(values: np.ndarray) -> list[bytes]:
    """Each number as the shortest text that reads back as the very same float, or int."""
    text: bytes = orjson.dumps(np.ascontiguousarray(values), option=orjson.OPT_SERIALIZE_NUMPY)
    return text[1:-1].split(b",")


def _rows(values: np.ndarray, *, blank_null: bool = False) -> list[bytes]:
    """Each row of a 2-D array as its numbers (as ``_cells`` prints them) and commas;
    with ``blank_null``, NaN as a blank cell."""
    text: bytes = orjson.dumps(np.ascontiguousarray(values), option=orjson.OPT_SERIALIZE_NUMPY)
    if blank_null:
        text = text.replace(b"null", b"")
    return text[2:-2].split(b"],[")


def _changed(rows: np.ndarray) -> np.ndarray:
    """Where a row differs from the one before, bit for bit (0.0 and -0.0 print
    differently); the first row always."""
    bits = np.ascontiguousarray(rows).view(np.int64).reshape(len(rows), -1)
    new = np.ones(len(rows), dtype=bool)
    new[1:] = (bits[1:] != bits[:-1]).any(axis=1)
    return new


def _spread(pieces: list[bytes], new: np.ndarray) -> list[bytes] | tuple[bytes, ...]:
    """Each row's piece, from the pieces of the rows where ``new`` starts a run."""
    if len(new) == 1:
        return pieces
    spread: tuple[bytes, ...] = itemgetter(*(np.cumsum(new) - 1).tolist())(pieces)
    return spread


def _csv_cell(text: str) -> bytes:
    """A text cell as the csv module writes it: quoted only when it must be."""
    if any(c in text for c in ',"\r\n'):
        text = '"' + text.replace('"', '""') + '"'
    return text.encode()


def frame_lines(
    times_s: np.ndarray, frames: Frames, commands: Commands, each_cm: np.ndarray | None = None
) -> bytes:
    """Frames as CSV lines, every number printed so that it reads back bit for bit;
    ``each_cm`` (frames x sensors, NaN missing): each sensor's raw reading, last.

    Each column is printed at once (by orjson's shortest round-trip form) and the lines
    are put together from them; the cells from the phase to the speed, and from the
    audience on, are printed once for a run of frames that repeat them (the arm resting
    at neutral, an audience and a strain that hold): a million frames take well under a
    second.
    """
    count = len(frames)
    if not count:
        return b""
    # the phase, motion, intensity, event, target and speed: once per run of equal ones
    # (equal bit for bit: 0.0 and -0.0 print differently)
    targets, speeds, phase = commands.targets, commands.speeds, frames.phase
    intensity_bits = np.ascontiguousarray(frames.intensity).view(np.int64)
    target_bits = np.ascontiguousarray(targets).view(np.int64)
    new = np.ones(count, dtype=bool)
    new[1:] = (
        (phase[1:] != phase[:-1])
        | (intensity_bits[1:] != intensity_bits[:-1])
        | frames.fired[1:]
        | (target_bits[1:] != target_bits[:-1]).any(axis=1)
        | (speeds[1:] != speeds[:-1])
    )
    labels = [
        f"{phase.value},".encode() + _csv_cell(frames.motion(code))
        for code, phase in enumerate(PHASES)
    ]
    events = {
        (fired, code): event_of(fired, code).encode()
        for fired in (False, True)
        for code in range(len(PHASES))
    }
    tails = list(
        map(
            b",".join,
            zip(
                [labels[code] for code in phase[new].tolist()],
                _cells(frames.intensity[new]),
                [
                    events[k]
                    for k in zip(frames.fired[new].tolist(), phase[new].tolist(), strict=True)
                ],
                _rows(targets[new]),
                _cells(speeds[new]),
                strict=True,
            ),
        )
    )
    felt_labels = [phase.value.encode() for phase in PHASES]
    # the audience, felt phase, felt intensity, strain and tolerance: once per run of
    # equal ones too (an audience and a strain that hold, a felt intensity of 0 at rest)
    felt = np.column_stack(
        [
            frames.audience.astype(float),
            frames.felt_phase.astype(float),
            frames.felt_intensity,
            frames.strain,
            frames.tolerance_eff,
        ]
    )
    felt_new = _changed(felt)
    felt_tails = list(
        map(
            b",".join,
            zip(
                _cells(frames.audience[felt_new]),
                [felt_labels[code] for code in frames.felt_phase[felt_new].tolist()],
                _rows(felt[felt_new][:, 2:]),
                strict=True,
            ),
        )
    )
    # the time, reading (missing: NaN -> null -> blank), distance, n and s: numbers only
    numbers = np.column_stack(
        [
            np.array(times_s, dtype=float),
            frames.distance_raw_cm,
            frames.distance_cm,
            frames.n,
            frames.s,
        ]
    )
    lines = zip(
        _cells(np.arange(frames.first, frames.first + count)),
        _rows(numbers, blank_null=bool(np.isnan(frames.distance_raw_cm).any())),
        _spread(tails, new),
        _cells(frames.approach_cm_s),
        _spread(felt_tails, felt_new),
        strict=True,
    )
    rows = map(b",".join, lines)
    if each_cm is not None:
        rows = map(b",".join, zip(rows, _rows(each_cm, blank_null=True), strict=True))
    return b"\n".join(rows) + b"\n"


def partial_path(path: Path) -> Path:
    """Where a frame CSV is written until it is whole."""
    return path.with_name(path.name + ".partial")


def writing_path(path: Path) -> Path:
    """Where output for ``path`` is written until it is whole: NAME.partial, or the path
    itself when it is no file of its own to rename onto: a device or a pipe, or a name of
    a stream (/dev/stdout, /proc/self/fd/1) even when the stream goes to a file (renaming
    onto /dev/stdout replaced it with a file)."""
    if path.exists() and (not path.is_file() or names_a_stream(path)):
        return path
    return partial_path(path)


@contextmanager
def whole_output(out: Path) -> Iterator[BinaryIO]:
    """``out`` opened for writing as NAME.partial (``writing_path``), which takes its name
    once whole: output that fails leaves no file that passes for a whole one, and a
    failed write is the user's one line (a full disk, a folder not writable)."""
    writing = writing_path(out)
    try:
        with writing.open("wb") as handle:
            yield handle
    except BaseException as exc:
        if writing != out:
            writing.unlink(missing_ok=True)
        if isinstance(exc, OSError) and not isinstance(exc, BrokenPipeError):
            raise InputError(Problem(f"cannot write: {exc.strerror}", source=str(out))) from None
        raise
    if writing != out:
        os.replace(writing, out)


def names_a_stream(path: Path) -> bool:
    """/dev/... and /proc/... name devices and the process's streams, never a file the
    user keeps, whatever the stream is redirected to."""
    where = str(path.absolute())
    return where.startswith(("/dev/", "/proc/")) or (
        path.is_symlink() and os.readlink(path).startswith("/proc/")
    )


class FrameWriter:
    """Writes replay's frame CSV as NAME.partial, which takes its name at ``close``: an
    interrupted or failed replay leaves no file that passes for a whole one, and no
    earlier file of that name is lost. (A path that is not a file, such as /dev/stdout or
    a pipe, is written as it is.) The live run writes its log with ``RunRecord``."""

    def __init__(self, path: Path, sensors: int | None = None) -> None:
        self.path = path
        self._writing = writing_path(path)
        with self._reporting():
            self._handle = self._writing.open("wb")
            self._handle.write(",".join(frame_columns(sensors)).encode() + b"\n")

    def write(
        self,
        times_s: np.ndarray,
        frames: Frames,
        commands: Commands,
        each: np.ndarray | None = None,
    ) -> None:
        with self._reporting():
            self._handle.write(frame_lines(times_s, frames, commands, each))

    def close(self) -> None:
        with self._reporting():
            self._handle.close()
            if self._writing != self.path:
                self._writing.replace(self.path)

    def discard(self) -> None:
        """Close without keeping what was written (a replay that did not finish)."""
        with contextlib.suppress(OSError):
            self._handle.close()
        if self._writing != self.path:
            self._writing.unlink(missing_ok=True)

    @contextmanager
    def _reporting(self) -> Iterator[None]:
        """A write error is the user's to fix (a full disk, a folder not theirs); a closed
        pipe (``--out /dev/stdout | head``) is not an error at all: it goes on up, and the
        command stops quietly as for any other closed output."""
        try:
            yield
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise InputError(
                Problem(f"cannot write the frame log: {exc.strerror}", source=str(self.path))
            ) from None

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def torn_end(path: Path) -> int | None:
    """The line number of a frame log's last row when it has no line end, else None.
    avoidctl ends every row it writes with one, so a row without is a row cut as it was
    written (a run killed mid-write, a copy cut short), its last cell perhaps short of
    digits (0.75 cut to 0.7): readers leave it out (``whole_lines``) and say so
    (``torn_note``). A distance log from another tool may lack its last line end: this
    is for frame logs only."""
    with path.open("rb") as handle:
        size = handle.seek(0, os.SEEK_END)
        if size == 0:
            return None
        handle.seek(size - 1)
        if handle.read(1) == b"\n":
            return None
        handle.seek(0)
        ends = sum(block.count(b"\n") for block in iter(lambda: handle.read(1 << 20), b""))
    return ends + 1 if ends else None  # no line end at all: a header alone


def whole_lines(lines: Iterable[str]) -> Iterator[str]:
    """The lines that end with a line end: all but a torn last one (``torn_end``)."""
    return (line for line in lines if line.endswith("\n"))


def torn_note(line: int) -> str:
    return (
        f"line {line}: the last row has no line end (cut as it was written): left out; "
        f"the {line - 2} rows before it used"
    )


def read_frames(path: Path) -> Iterator[dict[str, str]]:
    """The rows of a frame CSV as dicts (for tools and tests that compare logs)."""
    check_input(path, "log")
    with path.open(newline="", encoding="utf-8") as handle:
        yield from csv.DictReader(handle)
