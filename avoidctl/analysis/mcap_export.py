"""A frame log exported (``avoidctl export``), and as ROS 2 messages: the topics that a
run publishes with ``--ros2`` and an MCAP file of a log carry, their ros2msg definitions,
and the one mapping from a frame to its messages, so that a recording and a live run have
the same names, types and values.

The MCAP file is written by mcap-ros2-support from these definitions (CDR, as a ROS 2
node writes it; no DDS needed): ``ros2 bag play``, Foxglove and PlotJuggler open it. Each
message's log and publish time is its frame's time.

The layouts are a ROS 2 release's (``Distro``): sensor_msgs/Range gained ``float32
variance`` in Jazzy (ros2/common_interfaces#181): a Jazzy node does not read a Humble
node's Range (4 bytes short), and a Humble node need not read a Jazzy node's.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

from avoidctl.analysis.frame_log import is_frame_log, read_frames, writing_path
from avoidctl.config.csvfile import check_width
from avoidctl.config.profile import Clamp
from avoidctl.errors import InputError, Problem

_RULE = "=" * 80
_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_DEPENDS = {"std_msgs/Header": _HEADER, "builtin_interfaces/Time": _TIME}


def _with_header(text: str) -> str:
    """A definition that has a Header, with the definitions it uses after it."""
    return text + "".join(f"{_RULE}\nMSG: {name}\n{body}" for name, body in _DEPENDS.items())


@dataclass(frozen=True, slots=True)
class Topic:
    name: str  # the ROS 2 name
    type: str  # the ROS 2 type, as ros2 bag and Foxglove name it
    definition: str  # its ros2msg text


_RANGE = (
    "uint8 ULTRASOUND=0\nuint8 INFRARED=1\nstd_msgs/Header header\nuint8 radiation_type\n"
    "float32 field_of_view\nfloat32 min_range\nfloat32 max_range\nfloat32 range\n"
)
RANGE = Topic(
    "/avoidctl/range", "sensor_msgs/msg/Range", _with_header(_RANGE + "float32 variance\n")
)
RANGE_WITHOUT_VARIANCE = Topic(RANGE.name, RANGE.type, _with_header(_RANGE))  # Humble's, Iron's
DISLIKE = Topic("/avoidctl/dislike", "std_msgs/msg/Float64", "float64 data\n")
MOMENTARY = Topic("/avoidctl/momentary", "std_msgs/msg/Float64", "float64 data\n")
PHASE = Topic("/avoidctl/phase", "std_msgs/msg/String", "string data\n")
JOINT_TARGETS = Topic(
    "/avoidctl/joint_targets",
    "sensor_msgs/msg/JointState",
    _with_header(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\n"
    ),
)


@dataclass(frozen=True, slots=True)
class Distro:
    """A ROS 2 release, as far as the messages avoidctl reads and writes differ between
    releases: a run and an export use the layouts of the peers' release."""

    name: str
    range_variance: bool  # sensor_msgs/Range has ``variance`` (Jazzy and later)

    @property
    def range_topic(self) -> Topic:
        return RANGE if self.range_variance else RANGE_WITHOUT_VARIANCE

    @property
    def topics(self) -> tuple[Topic, ...]:
        """What a run publishes with ``--ros2`` and an MCAP file holds."""
        return (self.range_topic, DISLIKE, MOMENTARY, PHASE, JOINT_TARGETS)


DISTROS = {
    **{name: Distro(name, range_variance=False) for name in ("foxy", "galactic", "humble", "iron")},
    **{
        name: Distro(name, range_variance=True)
        for name in ("jazzy", "kilted", "lyrical", "rolling")
    },
}


def ros2_distro(given: str | None) -> Distro:
    """The release of ``--ros2-distro`` (in any case), else of ``ROS_DISTRO`` (a sourced
    ROS 2 sets it), else Jazzy; a name not known is the user's error."""
    if given is not None:
        where, name = "--ros2-distro", given
    else:
        where, name = "ROS_DISTRO", os.environ.get("ROS_DISTRO", "").strip() or "jazzy"
    distro = DISTROS.get(name.casefold())
    if distro is None:
        raise InputError(
            Problem(
                f"{name!r} is not a ROS 2 release avoidctl knows: one of {', '.join(DISTROS)} "
                "(a later release has Jazzy's layouts: --ros2-distro jazzy)",
                field=where,
            )
        )
    return distro


# The myCobot 280's joints as its URDF (elephantrobotics' mycobot_description) names them.
JOINT_NAMES = (
    "joint2_to_joint1",
    "joint3_to_joint2",
    "joint4_to_joint3",
    "joint5_to_joint4",
    "joint6_to_joint5",
    "joint6output_to_joint6",
)
SENSOR_FRAME_ID = "avoidctl_sensor"
HC_SR04_FIELD_OF_VIEW_RAD = math.radians(15.0)


@dataclass(frozen=True, slots=True)
class FrameValues:
    """What one frame publishes: its time, the filtered distance, s, n, the phase and the
    joint targets sent (degrees, as the log has them)."""

    stamp_ns: int
    distance_cm: float
    s: float
    n: float
    phase: str
    targets_deg: tuple[float, ...]


def messages(
    values: FrameValues, clamp_cm: tuple[float, float], distro: Distro
) -> dict[Topic, dict[str, Any]]:
    """A frame's messages in ``distro``'s layouts, each as nested dicts of its fields. The
    Range's limits are the profile's clamp, so a distance the model reads as nobody there
    (``above_max_cm``) is out of range, as ROS 2 consumers read it."""
    sec, nanosec = divmod(values.stamp_ns, 1_000_000_000)
    stamp = {"sec": sec, "nanosec": nanosec}
    reading = {
        "header": {"stamp": stamp, "frame_id": SENSOR_FRAME_ID},
        "radiation_type": 0,  # ULTRASOUND
        "field_of_view": HC_SR04_FIELD_OF_VIEW_RAD,
        "min_range": clamp_cm[0] / 100,
        "max_range": clamp_cm[1] / 100,
        "range": values.distance_cm / 100,
    }
    if distro.range_variance:
        reading["variance"] = 0.0  # not known
    return {
        distro.range_topic: reading,
        DISLIKE: {"data": values.s},
        MOMENTARY: {"data": values.n},
        PHASE: {"data": values.phase},
        JOINT_TARGETS: {
            "header": {"stamp": stamp, "frame_id": ""},
            "name": list(JOINT_NAMES),
            "position": [math.radians(x) for x in values.targets_deg],
            "velocity": [],
            "effort": [],
        },
    }


@dataclass(frozen=True, slots=True)
class LogClock:
    """What the log's sidecar says of a run's clock and clamp; a frame log without a
    sidecar (replay's) starts at 0 and has the default profile's clamp."""

    first_frame_ns: int
    clamp_cm: tuple[float, float]


def log_clock(log: Path) -> LogClock:
    default = Clamp()
    sidecar = log.with_suffix(".json")
    if not sidecar.is_file():
        return LogClock(0, (default.min_cm, default.max_cm))
    try:
        data = json.loads(sidecar.read_text(encoding="utf-8"))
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


@contextmanager
def _output(out: Path) -> Iterator[BinaryIO]:
    """``out`` opened for writing as NAME.partial, which takes its name once whole: an
    export that fails leaves no file that passes for a whole one."""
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


def write_mcap(log: Path, out: Path, distro: Distro) -> int:
    """The log as an MCAP file at ``out``, in ``distro``'s layouts; the number of frames."""
    try:
        from mcap_ros2.writer import Writer
    except ImportError:
        raise InputError(
            Problem("MCAP needs the mcap-ros2-support package: pip install 'avoidctl[mcap]'")
        ) from None

    clock = log_clock(log)
    frames = 0
    with _output(out) as handle:
        writer = Writer(handle)
        schemas = {t: writer.register_msgdef(t.type, t.definition) for t in distro.topics}
        for values in frame_values(log, clock):
            for topic, message in messages(values, clock.clamp_cm, distro).items():
                writer.write_message(
                    topic.name,
                    schemas[topic],
                    message,
                    log_time=values.stamp_ns,
                    publish_time=values.stamp_ns,
                    sequence=frames,
                )
            frames += 1
        writer.finish()  # type: ignore[no-untyped-call]
    return frames


def write_csv(log: Path, out: Path) -> int:
    """The frame log's columns and rows as read (``export --format csv``); the number of
    frames."""
    columns = check_frame_log(log)
    frames = 0
    with _output(out) as handle, io.TextIOWrapper(handle, "utf-8", newline="") as text:
        writer = csv.DictWriter(text, columns, lineterminator="\n")
        writer.writeheader()
        for row in read_frames(log):
            writer.writerow(row)
            frames += 1
    return frames
