"""A frame log read for an export: the values each frame publishes, stamped on the run's
clock (its sidecar's first frame time), with the Range limits of the run's clamp; the
run's events (an avoidance shown or masked, from the log; the experimenter's marks,
notes and audience changes, from the sidecar); and the ROS 2 release the run met."""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avoidctl.config.input_files import check_input, read_input
from avoidctl.config.profile import Clamp
from avoidctl.errors import InputError, Problem
from avoidctl.records.csvfile import check_width
from avoidctl.records.foxglove_channels import FoxgloveFrame
from avoidctl.records.frame_log import is_frame_log, torn_end, whole_lines
from avoidctl.records.ros2_topics import DISTROS, Distro, Event, FrameValues, ros2_distro
from avoidctl.records.run_files import existing_sidecar, sidecar_for
from avoidctl.step.phases import AVOID_EVENT, MASKED_EVENT

# a frame's number -> its e_th and e_max (None: not known)
Thresholds = Callable[[int], tuple[float | None, float | None]]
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
    sensor_names: tuple[str, ...] = ()  # of several sensors, as the run's profile names them

    def stamp_ns(self, row: Row) -> int:
        """The frame's time on the run's clock."""
        return self.first_frame_ns + round(row.number("time_s") * 1e9)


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
        _sensor_names((data.get("profile") or {}).get("sensors")),
    )


def _sensor_names(sensors: object) -> tuple[str, ...]:
    """The names a profile's ``sensors`` section gives (``each``, or s1..sN for a
    ``count``, as SensorsSection.specs has them); () when it says none."""
    if not isinstance(sensors, dict):
        return ()
    each, count = sensors.get("each"), sensors.get("count")
    if isinstance(each, list):
        return tuple(str(s.get("name")) for s in each if isinstance(s, dict))
    return tuple(f"s{k}" for k in range(1, count + 1)) if isinstance(count, int) else ()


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
            side = existing_sidecar(log) or sidecar_for(log)
            raise InputError(Problem(why, str(side), field="ros2_distro"))
        return DISTROS[recorded.casefold()], "the run's, from its sidecar", None
    distro = ros2_distro(given)
    from_env = "ROS_DISTRO" if os.environ.get("ROS_DISTRO", "").strip() else "the default"
    how = "--ros2-distro" if given is not None else from_env
    if recorded is None or recorded.casefold() == distro.name:
        return distro, how, None
    said = f"the run met {recorded} nodes (its sidecar): writing {distro.name}'s layouts"
    return distro, how, said + ", as --ros2-distro says"


@dataclass(frozen=True, slots=True)
class Row:
    """One frame of a log, its cells by column name, read as replay reads a frame log:
    a cell that is not a number where one is needed is the user's error, naming its line."""

    cells: dict[str, str]
    source: str
    line: int
    sensors: tuple[str, ...] = ()  # each sensor's raw column of several, 1..K (the log's)

    def number(self, column: str) -> float:
        value = self._float(column)
        if not math.isfinite(value):
            raise InputError(Problem("expected a finite number", self.source, self.line, column))
        return value

    def reading(self, column: str) -> float:
        """A number, or NaN for a blank cell (a missing reading; a value not known)."""
        return math.nan if self.cells[column] in ("", "null") else self._float(column)

    def optional(self, column: str) -> float | None:
        """A finite number, or None for a blank cell (no reading)."""
        return None if self.cells[column] in ("", "null") else self.number(column)

    def _float(self, column: str) -> float:
        cell = self.cells[column]
        try:
            return float(cell)
        except ValueError:
            raise InputError(
                Problem(f"expected a number, not {cell!r}", self.source, self.line, column)
            ) from None


def frame_rows(log: Path) -> Iterator[Row]:
    """The log's frames, by column name (a log with more columns reads the same), each
    row whole: a row cut short is the user's error, naming its line."""
    header = check_frame_log(log)
    source = str(log)
    sensors = tuple(
        sorted(
            (c for c in header if c.startswith("distance_raw_cm_")),
            key=lambda c: int(c.rpartition("_")[2]),
        )
    )
    torn = torn_end(log)  # its last row cut as it was written: left out (cli/export says so)
    with log.open(newline="", encoding="utf-8") as handle:
        rows = csv.reader(handle if torn is None else whole_lines(handle))
        next(rows)  # the header, checked above
        for cells in rows:
            line = rows.line_num
            if not cells:  # an empty line holds no frame (DictReader's rule, kept)
                continue
            check_width(cells, len(header), [], source, line, whole=True)
            yield Row(dict(zip(header, cells, strict=True)), source, line, sensors)


def targets_deg(row: Row) -> tuple[float, ...]:
    return tuple(row.number(f"target_j{j}") for j in range(1, 7))


def frame_values(log: Path, clock: LogClock) -> Iterator[LogFrame]:
    """The log's frames as the ROS 2 topics publish them, each with the events of the
    log's ``event`` column and the sidecar's of its frame (or of a frame the log does not
    have, with the next it has)."""
    keyed = list(clock.keyed)
    for row in frame_rows(log):
        named = clock.sensor_names
        if len(named) != len(row.sensors):  # a replay's log: the profile's names not known
            named = tuple(f"s{k}" for k in range(1, len(row.sensors) + 1))
        values = FrameValues(
            clock.stamp_ns(row),
            row.number("distance_cm"),
            row.number("s"),
            row.number("n"),
            row.cells["phase"],
            targets_deg(row),
            measured=row.optional("distance_raw_cm") is not None,
            each=tuple(zip(named, map(row.optional, row.sensors), strict=True)),
        )
        frame, time_s = int(row.number("frame")), row.number("time_s")
        events = []
        if kind := FRAME_EVENTS.get(row.cells["event"]):
            details = {
                "motion": row.cells["motion"],
                "intensity": row.number("intensity"),
                "s": row.number("s"),
                "distance_cm": row.number("distance_cm"),
            }
            events.append(Event(kind, frame, time_s, details))
        while keyed and keyed[0].frame <= frame:
            events.append(keyed.pop(0))
        yield LogFrame(values, events)


def foxglove_frames(log: Path, clock: LogClock, thresholds: Thresholds) -> Iterator[FoxgloveFrame]:
    """The log's frames as the Foxglove channels show them; ``thresholds`` are those of
    the profile each frame ran under. Columns a log of an earlier version lacks are read
    as a run then wrote them: the felt phase as the phase shown, e_th_eff not known."""
    for row in frame_rows(log):
        frame = int(row.number("frame"))
        e_th, e_max = thresholds(frame)
        tolerance_eff = row.reading("tolerance_eff") if "tolerance_eff" in row.cells else math.nan
        yield FoxgloveFrame(
            clock.stamp_ns(row),
            frame,
            row.number("distance_cm"),
            tuple(map(row.reading, row.sensors)),
            row.number("n"),
            row.number("s"),
            e_th,
            None if math.isnan(tolerance_eff) else tolerance_eff,
            e_max,
            row.cells["phase"],
            row.cells.get("felt_phase") or row.cells["phase"],
            row.cells["motion"],
            row.number("intensity"),
            row.cells["event"],
            targets_deg(row),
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
