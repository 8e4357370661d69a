"""`avoidctl export`: a frame log (a run's or a replay's) in another format: MCAP, with
the ROS 2 topics a run publishes with --ros2, for ros2 bag, Foxglove and PlotJuggler; or
CSV, the frame log's own columns as read."""

import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from avoidctl.cli.options import choice_option, note, usage_error


class Format(StrEnum):
    mcap = "mcap"
    csv = "csv"


class Schemas(StrEnum):
    ros2 = "ros2"
    foxglove = "foxglove"


def export(
    log: Annotated[Path, typer.Argument(metavar="LOG", help="A frame log (CSV) of run or replay.")],
    out: Annotated[
        Path,
        typer.Option(
            "--out", "-o", metavar="FILE", help="The file to write; - for standard output."
        ),
    ],
    format_: Annotated[
        Format,
        choice_option(
            Format,
            "--format",
            help="mcap: ROS 2 messages, CDR with ros2msg schemas, log time = the frame's "
            "time; csv: the frame log's columns as read.",
        ),
    ] = Format.mcap,
    schemas: Annotated[
        Schemas,
        choice_option(
            Schemas,
            "--schemas",
            help="With mcap: ros2, the ROS 2 topics of run --ros2 (ros2msg schemas, CDR); "
            "foxglove, the channels of run --foxglove in Foxglove's schemas (JSON and "
            "protobuf, no ROS message definitions; needs pip install 'avoidctl[foxglove]').",
        ),
    ] = Schemas.ros2,
    ros2_distro: Annotated[
        str | None,
        typer.Option(
            "--ros2-distro",
            metavar="NAME",
            help="With mcap: the ROS 2 release whose layouts the file has (sensor_msgs/Range: "
            "humble without variance; iron, jazzy, kilted, lyrical, rolling with it); "
            "default the run's (its sidecar's), else ROS_DISTRO, else jazzy.",
        ),
    ] = None,
) -> None:
    """Export a frame log: MCAP (ros2 bag play, Foxglove, PlotJuggler) or CSV.

    The MCAP file, as rosbag2 writes one, has per frame /avoidctl/range
    (sensor_msgs/Range, the filtered distance in m; none for a frame without a reading;
    +Inf for nobody there), /avoidctl/dislike and /avoidctl/momentary (std_msgs/Float64:
    s and n), /avoidctl/phase (std_msgs/String) and /avoidctl/joint_targets
    (sensor_msgs/JointState, radians); /avoidctl/range_1, _2 ... for each of several
    sensors; and /avoidctl/events (std_msgs/String, JSON: kind, frame, time_s, details),
    one message per avoidance shown or masked, mark, note and audience change. Stamps
    are the frame's time: a run's wall-clock time from its sidecar, else seconds from
    the log's start.
    """
    from avoidctl.analysis.export.frames import export_distro
    from avoidctl.analysis.export.writers import write_csv, write_foxglove_mcap, write_mcap
    from avoidctl.errors import check_output_path

    if format_ is Format.csv and ros2_distro is not None:
        raise usage_error("--ros2-distro is for --format mcap; a CSV has no ROS 2 layout")
    if format_ is Format.csv and schemas is Schemas.foxglove:
        raise usage_error("--schemas is for --format mcap; a CSV has the log's own columns")
    if schemas is Schemas.foxglove and ros2_distro is not None:
        raise usage_error("--ros2-distro is for --schemas ros2; Foxglove's schemas have no ROS")
    from avoidctl.cli.options import output_option
    from avoidctl.records.frame_log import names_a_stream, torn_end, torn_note
    from avoidctl.records.run_files import read_files

    out = output_option(out) or out
    check_output_path(out, "--out", inputs=read_files([log], {}))
    layouts = ""
    if format_ is Format.mcap and schemas is Schemas.foxglove:
        frames = write_foxglove_mcap(log, out)
    elif format_ is Format.mcap:
        distro, how, said_of_distro = export_distro(ros2_distro, log)
        if said_of_distro is not None:
            note(said_of_distro)
        frames = write_mcap(log, out, distro)
        layouts = f" in {distro.name}'s layouts ({how})"
    else:
        frames = write_csv(log, out)
    torn = torn_end(log)
    if torn is not None:
        note(f"{log}: {torn_note(torn)}")
    # the file itself may be standard output (--out -): the count goes to standard error
    said = sys.stderr if names_a_stream(out) else sys.stdout
    print(f"{out}: {frames} frames as {format_.value}{layouts}", file=said)
