"""A frame log read for an export: the values each frame publishes, stamped on the run's
clock (its sidecar's first frame time), with the Range limits of the run's clamp; the
run's events (an avoidance shown or masked, from the log; the experimenter's marks,
notes and audience changes, from the sidecar); and the ROS 2 release the run met."""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avoidctl.config.input_files import check_input, read_input
from avoidctl.config.profile import Clamp
from avoidctl.errors import InputError, Problem
from avoidctl.records.csvfile import check_width
from avoidctl.records.frame_log import is_frame_log
from avoidctl.records.ros2_topics import DISTROS, Distro, Event, FrameValues, ros2_distro
from avoidctl.step.phases import AVOID_EVENT, MASKED_EVENT

# the events a frame log marks, as the events topic names them
FRAME_EVENTS = {AVOID_EVENT: "avoidance", MASKED_EVENT: "masked"}
# what the sidecar keeps of the experimenter's keys: its field, the event's kind
KEYED_EVENTS = {"marks": "mark", "notes": "note", "audience_changes": "audience"}


@dataclass(frozen=True, slots=True)
class LogClock:
    """What the log's sidecar says of a run's clock and clamp, the ROS 2 release its peers
    had (None: not said) and the experimenter's events; a frame log without a sidecar
    (replay's) starts at 0 and has the default profile's clamp."""

    first_frame_ns: int
    clamp_cm: tuple[float, float]
    ros2_distro: str | None = None
    keyed: list[Event] = field(default_factory=list)  # in frame order


def log_clock(log: Path) -> LogClock:
    default = Clamp()
    sidecar = log.with_suffix(".json")
    if not sidecar.is_file():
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
    distro = data.get("ros2_distro")
    if distro is not None and not isinstance(distro, str):
        raise InputError(
            Problem("expected a ROS 2 release's name", str(sidecar), field="ros2_distro")
        )
    return LogClock(
        round(number(data.get("first_frame_unix_s", 0.0), "first_frame_unix_s") * 1e9),
        (
            number(clamp.get("min_cm", default.min_cm), "profile.clamp.min_cm"),
            number(clamp.get("max_cm", default.max_cm), "profile.clamp.max_cm"),
        ),
        distro,
        _keyed(data, str(sidecar), number),
    )


def _keyed(data: dict[str, Any], source: str, number: Any) -> list[Event]:
    """The marks, notes and audience changes the sidecar keeps, as events."""
    found = []
    for name, kind in KEYED_EVENTS.items():
        entries = data.get(name) or []
        for i, entry in enumerate(entries if isinstance(entries, list) else [None]):
            if not isinstance(entry, dict):
                raise InputError(Problem("expected a list of records", source, field=name))
            frame = number(entry.get("frame"), f"{name}[{i}].frame")
            time_s = number(entry.get("time_s"), f"{name}[{i}].time_s")
            details = {k: v for k, v in entry.items() if k not in ("frame", "time_s")}
            found.append(Event(kind, int(frame), time_s, details))
    return sorted(found, key=lambda event: event.frame)


@dataclass(frozen=True, slots=True)
class LogFrame:
    """A frame of the log: what it publishes, and what happened in it."""

    values: FrameValues
    events: list[Event]


def export_distro(given: str | None, log: Path) -> tuple[Distro, str, str | None]:
    """The ROS 2 release an export writes for, how it was chosen, and a note when
    ``--ros2-distro`` overrides the run's: the option's, else the run's (its sidecar's),
    else ``ROS_DISTRO``'s or Jazzy's."""
    recorded = log_clock(log).ros2_distro
    if given is None and recorded is not None:
        if recorded.casefold() not in DISTROS:
            why = f"{recorded!r} is not a ROS 2 release avoidctl knows: give --ros2-distro"
            raise InputError(Problem(why, str(log.with_suffix(".json")), field="ros2_distro"))
        return DISTROS[recorded.casefold()], "the run's, from its sidecar", None
    distro = ros2_distro(given)
    from_env = "ROS_DISTRO" if os.environ.get("ROS_DISTRO", "").strip() else "the default"
    how = "--ros2-distro" if given is not None else from_env
    if recorded is None or recorded.casefold() == distro.name:
        return distro, how, None
    said = f"the run met {recorded} nodes (its sidecar): writing {distro.name}'s layouts"
    return distro, how, said + ", as --ros2-distro says"


def frame_values(log: Path, clock: LogClock) -> Iterator[LogFrame]:
    """The log's frames, by column name (a log with more columns reads the same), each
    row whole and each cell checked, as replay reads a frame log: a row cut short or a
    cell that is not a number is the user's error, naming its line. Each frame has the
    events of the log's ``event`` column and the sidecar's of its frame (or of a frame
    the log does not have, with the next it has)."""
    header = check_frame_log(log)
    sensors = [c for c in header if c.startswith("distance_raw_cm_")]
    keyed = list(clock.keyed)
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

            def reading(
                column: str, number: Any = number, row: dict[str, str] = row
            ) -> float | None:
                return number(column) if row[column] else None  # blank: none

            values = FrameValues(
                clock.first_frame_ns + round(number("time_s") * 1e9),
                number("distance_cm"),
                number("s"),
                number("n"),
                row["phase"],
                tuple(number(f"target_j{j}") for j in range(1, 7)),
                measured=reading("distance_raw_cm") is not None,
                each_cm=tuple(reading(column) for column in sensors),
            )
            frame, time_s = int(number("frame")), number("time_s")
            events = []
            if kind := FRAME_EVENTS.get(row["event"]):
                details = {
                    "motion": row["motion"],
                    "intensity": number("intensity"),
                    "s": number("s"),
                }
                events.append(
                    Event(kind, frame, time_s, details | {"distance_cm": number("distance_cm")})
                )
            while keyed and keyed[0].frame <= frame:
                events.append(keyed.pop(0))
            yield LogFrame(values, events)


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
