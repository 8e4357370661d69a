"""A frame log read for an export: the values each frame publishes, stamped on the run's
clock (its sidecar's first frame time), with the Range limits of the run's clamp."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from avoidctl.config.input_files import check_input, read_input
from avoidctl.config.profile import Clamp
from avoidctl.errors import InputError, Problem
from avoidctl.records.csvfile import check_width
from avoidctl.records.frame_log import is_frame_log
from avoidctl.records.ros2_topics import FrameValues
from avoidctl.records.run_files import existing_sidecar


@dataclass(frozen=True, slots=True)
class LogClock:
    """What the log's sidecar says of a run's clock and clamp; a frame log without a
    sidecar (replay's) starts at 0 and has the default profile's clamp."""

    first_frame_ns: int
    clamp_cm: tuple[float, float]


def log_clock(log: Path) -> LogClock:
    default = Clamp()
    sidecar = existing_sidecar(log)
    if sidecar is None or not sidecar.is_file():
        return LogClock(0, (default.min_cm, default.max_cm))
    try:
        data = json.loads(read_input(sidecar, "sidecar"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(Problem(f"cannot read the run's sidecar: {exc}", str(sidecar))) from None

    def number(value: object, name: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(Problem("expected a number", str(sidecar), field=name))
        return float(value)

    data = data if isinstance(data, dict) else {}
    clamp = (data.get("profile") or {}).get("clamp") or {}
    return LogClock(
        round(number(data.get("first_frame_unix_s", 0.0), "first_frame_unix_s") * 1e9),
        (
            number(clamp.get("min_cm", default.min_cm), "profile.clamp.min_cm"),
            number(clamp.get("max_cm", default.max_cm), "profile.clamp.max_cm"),
        ),
    )


def frame_values(log: Path, clock: LogClock) -> Iterator[FrameValues]:
    """The log's frames, by column name (a log with more columns reads the same), each
    row whole and each cell checked, as replay reads a frame log: a row cut short or a
    cell that is not a number is the user's error, naming its line."""
    header = check_frame_log(log)
    source = str(log)
    with log.open(newline="", encoding="utf-8") as handle:
        rows = csv.reader(handle)
        next(rows)  # the header, checked above
        for cells in rows:
            line = rows.line_num
            if not cells:  # an empty line holds no frame (DictReader's rule, kept)
                continue
            check_width(cells, len(header), [], source, line, whole=True)
            row = dict(zip(header, cells, strict=True))

            def number(column: str, row: dict[str, str] = row, line: int = line) -> float:
                try:
                    value = float(row[column])
                except ValueError:
                    raise InputError(
                        Problem(f"expected a number, not {row[column]!r}", source, line, column)
                    ) from None
                if not math.isfinite(value):
                    raise InputError(Problem("expected a finite number", source, line, column))
                return value

            yield FrameValues(
                clock.first_frame_ns + round(number("time_s") * 1e9),
                number("distance_cm"),
                number("s"),
                number("n"),
                row["phase"],
                tuple(number(f"target_j{j}") for j in range(1, 7)),
            )


def check_frame_log(log: Path) -> list[str]:
    """The columns of a frame log; anything else is the user's error, saying what to do."""
    check_input(log, "log")
    try:
        with log.open(encoding="utf-8") as handle:
            header = handle.readline().strip().split(",")
    except FileNotFoundError:
        raise InputError(Problem("no such file", source=str(log))) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(Problem(f"cannot read: {exc}", source=str(log))) from None
    if not is_frame_log(header):
        raise InputError(
            Problem(
                "not a frame log (the CSV that run and replay --out write); a distance log "
                "becomes one with: avoidctl replay LOG --out FRAMES.csv",
                source=str(log),
                line=1,
            )
        )
    return header
