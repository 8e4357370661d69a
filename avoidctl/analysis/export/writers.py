"""A frame log exported (``avoidctl export``): as an MCAP file of the ROS 2 topics a run
publishes with ``--ros2``, or as CSV, the frame log's own columns as read.

The MCAP file is written by mcap-ros2-support from the topics' definitions (CDR, as a ROS
2 node writes it; no DDS needed): ``ros2 bag play``, Foxglove and PlotJuggler open it.
Each message's log and publish time is its frame's time.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from avoidctl.analysis.export.frames import check_frame_log, frame_values, log_clock
from avoidctl.errors import InputError, Problem, require_extra
from avoidctl.records.frame_log import read_frames, writing_path
from avoidctl.records.ros2_topics import Distro, messages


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
    from mcap_ros2.writer import Writer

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
