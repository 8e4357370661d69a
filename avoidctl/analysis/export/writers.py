"""A frame log exported (``avoidctl export``): as an MCAP file of the ROS 2 topics a run
publishes with ``--ros2`` (or in Foxglove's own schemas, ``--schemas foxglove``), or as CSV,
the frame log's own columns as read.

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
from pathlib import Path
from typing import Any, BinaryIO

from avoidctl.analysis.export.frames import (
    Thresholds,
    check_frame_log,
    foxglove_frames,
    frame_rows,
    frame_values,
    log_clock,
)
from avoidctl.analysis.replay.settings import settings_for
from avoidctl.errors import require_extra
from avoidctl.records.foxglove_channels import FoxgloveChannels
from avoidctl.records.frame_log import whole_output
from avoidctl.records.ros2_topics import EVENTS, Distro, Topic, messages, offered_qos_profiles
from avoidctl.records.run_files import existing_sidecar


def write_mcap(log: Path, out: Path, distro: Distro) -> int:
    """The log as an MCAP file at ``out``, in ``distro``'s layouts; the number of frames."""
    require_extra("mcap", "MCAP")
    from mcap.writer import Writer
    from mcap_ros2._dynamic import serialize_dynamic  # mcap_ros2.writer's own encoder

    clock = log_clock(log)
    qos = {"offered_qos_profiles": offered_qos_profiles(distro)}
    frames = 0
    with whole_output(out) as handle:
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


def write_foxglove_mcap(log: Path, out: Path) -> int:
    """The log as an MCAP file at ``out`` of the channels ``run --foxglove`` serves, in
    Foxglove's schemas, written by the Foxglove SDK; the number of frames. The thresholds
    are those each frame ran under (``_thresholds``)."""
    require_extra("foxglove", "export --schemas foxglove")
    from foxglove.mcap import MCAPWriteOptions

    import foxglove

    clock = log_clock(log)
    frames = 0
    thresholds = _thresholds(log)
    context = foxglove.Context()
    with whole_output(out) as handle:
        forward = _Forward(handle)
        options = MCAPWriteOptions(disable_seeking=True)
        writer = foxglove.open_mcap(forward, context=context, writer_options=options)
        channels = FoxgloveChannels(context, clock.clamp_cm)
        for values in foxglove_frames(log, clock, thresholds):
            channels.log(values)
            frames += 1
        try:
            writer.close()
        except RuntimeError:  # the SDK's FoxgloveError; the stream's own error says why
            if forward.failed is None:
                raise
        if forward.failed is not None:
            raise forward.failed
    return frames


def _thresholds(log: Path) -> Thresholds:
    """Each frame's e_th and e_max: those of the run's profile, and of each hot reload
    from its frame on, as a replay of the log has them; not known for a log without its
    run's sidecar (a replay's frames), which does not say what profile made it."""
    if existing_sidecar(log) is None:
        return lambda _: (None, None)
    settings = settings_for(log)
    reloads = [(f, p.params) for f, p in reversed(settings.switches)]

    def at(frame: int) -> tuple[float | None, float | None]:
        # a reload read at frame F is in force from frame F + 1, as the live loop has it
        params = next((p for f, p in reloads if f < frame), settings.pipeline.params)
        return params.tolerance, params.max_dislike

    return at


class _Forward:
    """A file or stream (a pipe: --out -) as the SDK's MCAP writer writes one with seeking
    disabled: forward only, asking where it is. What the stream raised is kept, for the
    SDK only logs it."""

    def __init__(self, handle: BinaryIO) -> None:
        self.handle = handle
        self.at = 0
        self.failed: OSError | None = None

    def write(self, data: Any) -> int:
        try:
            written = self.handle.write(data)
        except OSError as exc:
            self.failed = self.failed or exc
            raise
        self.at += written
        return written

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        if (offset, whence) in ((0, os.SEEK_CUR), (self.at, os.SEEK_SET)):
            return self.at
        raise io.UnsupportedOperation("written forward only")

    def flush(self) -> None:
        try:
            self.handle.flush()
        except OSError as exc:
            self.failed = self.failed or exc
            raise


def write_csv(log: Path, out: Path) -> int:
    """The frame log's columns and rows as read (``export --format csv``); the number of
    frames."""
    columns = check_frame_log(log)
    frames = 0
    with whole_output(out) as handle, io.TextIOWrapper(handle, "utf-8", newline="") as text:
        writer = csv.DictWriter(text, columns, lineterminator="\n")
        writer.writeheader()
        for row in frame_rows(log):
            writer.writerow(row.cells)
            frames += 1
    return frames
