"""A frame log exported (``avoidctl export``): as an MCAP file of the ROS 2 topics a run
publishes with ``--ros2``, or as CSV, the frame log's own columns as read.

The MCAP file is as rosbag2 writes one (its ``mcap`` storage): profile ``ros2``, one
ros2msg schema per message type, a channel per topic with CDR messages (encoded by
mcap-ros2-support from the definitions, as a ROS 2 node writes them; no DDS needed) and
the QoS its publisher offered in ``offered_qos_profiles``. ``ros2 bag play``, ``rosbags``,
Foxglove and PlotJuggler open it. Each message's log and publish time is its frame's
time; the run's events are on their own topic, one message each, at their frame's time.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

from avoidctl.analysis.export.frames import check_frame_log, frame_values, log_clock
from avoidctl.errors import InputError, Problem, require_extra
from avoidctl.records.frame_log import read_frames, writing_path
from avoidctl.records.ros2_topics import EVENTS, Distro, Topic, messages, offered_qos_profiles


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
    require_extra("mcap", "MCAP")
    from mcap.writer import Writer
    from mcap_ros2._dynamic import serialize_dynamic  # mcap_ros2.writer's own encoder

    clock = log_clock(log)
    qos = {"offered_qos_profiles": offered_qos_profiles(distro)}
    frames = 0
    with _output(out) as handle:
        writer = Writer(handle)
        writer.start(profile="ros2", library="avoidctl")
        schemas: dict[str, int] = {}  # by type: one schema each, as rosbag2 writes them
        channels: dict[str, tuple[int, Any]] = {}  # by topic: its id and its encoder

        def channel(topic: Topic) -> tuple[int, Any]:
            if topic.name not in channels:
                if topic.type not in schemas:
                    data = topic.definition.encode()
                    schemas[topic.type] = writer.register_schema(topic.type, "ros2msg", data)
                encode = serialize_dynamic(topic.type, topic.definition)[topic.type]
                at = writer.register_channel(topic.name, "cdr", schemas[topic.type], qos)
                channels[topic.name] = (at, encode)
            return channels[topic.name]

        for topic in (*distro.topics, EVENTS):  # every run's channels, even if empty
            channel(topic)
        for frame in frame_values(log, clock):
            stamp = frame.values.stamp_ns
            published = messages(frame.values, clock.clamp_cm, distro).items()
            for topic, message in [*published, *((EVENTS, e.message()) for e in frame.events)]:
                at, encode = channel(topic)
                writer.add_message(at, stamp, encode(message), stamp, sequence=frames)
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
