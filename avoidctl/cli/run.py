"""`avoidctl run`: the robot live, on hardware or with --sim; the loop itself is
avoidctl.live.run, imported only when the command runs."""

from pathlib import Path
from typing import Annotated

import typer

from avoidctl.cli.options import (
    DomOpt,
    ProfileOpt,
    RelOpt,
    RunArmBaudOpt,
    RunArmOpt,
    RunAudienceOpt,
    RunSensorOpt,
    SensorBaudOpt,
    SetOpt,
    build_pipeline,
    load_setup,
    note_idle_audience,
    split_audience,
    usage_error,
)
from avoidctl.records.ros2_names import STOP
from avoidctl.step.names import FOXGLOVE_ADDRESS, PI_ARM_PORT


def run(
    profile: ProfileOpt = "default",
    relationship: RelOpt = None,
    dominance: DomOpt = None,
    set_: SetOpt = None,
    sensor: RunSensorOpt = None,
    sensor_baud: SensorBaudOpt = 115200,
    arm: RunArmOpt = None,
    arm_baud: RunArmBaudOpt = 1_000_000,
    duration: Annotated[
        float | None,
        typer.Option(
            min=0.1, help="End after this many seconds of loop, from the first frame (>= 0.1)."
        ),
    ] = None,
    log: Annotated[
        Path | None,
        typer.Option(
            help=(
                "Frame CSV to write (its sidecar LOG.run.json goes beside it); "
                "default runs/<time>-<rel>-<dom>.csv."
            )
        ),
    ] = None,
    live: Annotated[
        bool, typer.Option("--live/--no-live", help="Live panel (when output is a terminal).")
    ] = True,
    sim: Annotated[
        bool,
        typer.Option(
            "--sim", help="Use a virtual Arduino and myCobot with a scripted scene: no hardware."
        ),
    ] = False,
    calibration: Annotated[
        str | None,
        typer.Option(
            help="Sensor calibration file, or 'none'; default: the one saved by `avoidctl "
            "calibrate sensor` for this sensor, if any."
        ),
    ] = None,
    force_calibration: Annotated[
        bool,
        typer.Option(
            "--force-calibration",
            help="Use a calibration unlike any HC-SR04's (scale outside 0.8..1.25, offset over "
            "5 cm, residuals over 2 cm RMS), with a warning kept in the sidecar; refused "
            "without it.",
        ),
    ] = False,
    realtime: Annotated[
        bool,
        typer.Option(
            "--realtime",
            help="Run the loop at real-time priority (SCHED_FIFO 10) for steady frames on a "
            "busy machine; where that is not permitted, a higher nice priority, said on "
            "stderr. The sidecar records what the run obtained.",
        ),
    ] = False,
    audience: RunAudienceOpt = None,
    person: Annotated[
        str | None,
        typer.Option(
            metavar="ID",
            help="Start from the long-term strain this person (a participant code, never a "
            "name) left at the end of their last run, decayed for the time since, and keep "
            "theirs for the next (needs the profile's long_term on). See `avoidctl people`.",
        ),
    ] = None,
    ros2: Annotated[
        bool,
        typer.Option(
            "--ros2",
            help="Publish each frame on ROS 2 as node /avoidctl: its range, dislike, "
            "momentary, phase, joint_targets and events; joint_states, tf_static and "
            "diagnostics (needs pip install 'avoidctl[ros2]'). See the docs: ROS 2.",
        ),
    ] = False,
    ros2_domain: Annotated[
        int | None,
        typer.Option(
            "--ros2-domain",
            metavar="N",
            min=0,
            max=232,
            help="ROS 2 domain id of --ros2 and --sensor ros2:...; default ROS_DOMAIN_ID, or 0.",
        ),
    ] = None,
    ros2_distro: Annotated[
        str | None,
        typer.Option(
            "--ros2-distro",
            metavar="NAME",
            help="ROS 2 release of the nodes that --ros2 and --sensor ros2:... meet, whose "
            "sensor_msgs/Range layout they use: humble (without variance), iron, jazzy, "
            "kilted, lyrical or rolling (with it); default ROS_DISTRO, or jazzy.",
        ),
    ] = None,
    foxglove: Annotated[
        str | None,
        typer.Option(
            "--foxglove",
            metavar="HOST:PORT",
            help="Serve each frame to the Foxglove app over its WebSocket protocol, no ROS "
            "needed: the range, s with e_th and e_max, n, the phase, the arm, the events; "
            f"HOST:PORT may be left out ({FOXGLOVE_ADDRESS}), port 0 is any free one "
            "(needs pip install 'avoidctl[foxglove]'; layout: foxglove/avoidctl-layout.json).",
        ),
    ] = None,
    ros2_name: Annotated[
        str | None,
        typer.Option(
            "--ros2-name",
            metavar="NAME",
            help="The ROS 2 node's name (ros2 node list); its own topics are under it. "
            "Default avoidctl.",
        ),
    ] = None,
    ros2_namespace: Annotated[
        str | None,
        typer.Option(
            "--ros2-namespace",
            metavar="NS",
            help="The ROS 2 node's namespace: every topic of the run is under it, and a "
            "relative ros2:TOPIC is read in it. Default /.",
        ),
    ] = None,
    ros2_stop: Annotated[
        str,
        typer.Option(
            "--ros2-stop",
            metavar="TOPIC",
            help="Where a std_msgs/Empty stops the run (exit 0, arm to neutral); ~/ is the "
            "node's own.",
        ),
    ] = STOP,
    ros2_max_age_s: Annotated[
        float,
        typer.Option(
            "--ros2-max-age",
            metavar="SECONDS",
            min=0.0,
            help="With --sensor ros2:...: a Range stamped further than this from now is stale: "
            "not used, counted in the sidecar, said once (an unstamped one is used).",
        ),
    ] = 0.3,
) -> None:
    """Run the robot live at 10 fps: sensor -> dislike -> motion -> arm, logged frame by frame.

    Exit status: 0 at the end of --duration; 130 on Ctrl-C, 143 on SIGTERM, 129 on
    SIGHUP (a closed terminal; ignored under nohup), 131 on SIGQUIT; 3 when the sensor
    is lost; 4 when the arm is lost (then no further command is sent); 5 when the log
    cannot be written (a full disk); 2 for bad input; 1 when its output closes or on an
    unexpected error. On every other stop the arm returns slowly to neutral and stays
    powered with its servos held.
    """
    from avoidctl.live.run import run as run_loop
    from avoidctl.live.setup import RunOptions

    if sim and (sensor is not None or arm is not None):
        raise usage_error(
            "--sim brings its own virtual sensor and arm: leave out --sensor and --arm"
        )

    count, topic = split_audience(audience)
    pipeline = build_pipeline(load_setup(profile, set_), relationship, dominance)
    note_idle_audience(pipeline, bool(count or topic))
    options = RunOptions(
        sensor=sensor,
        sensor_baud=sensor_baud,
        arm=arm or PI_ARM_PORT,
        arm_baud=arm_baud,
        duration_s=duration,
        log=log,
        live=live,
        sim=sim,
        overrides=set_ or [],
        calibration=calibration,
        force_calibration=force_calibration,
        realtime=realtime,
        ros2=ros2,
        ros2_domain=ros2_domain,
        ros2_distro=ros2_distro,
        foxglove=foxglove,
        ros2_name=ros2_name,
        ros2_namespace=ros2_namespace,
        ros2_stop=ros2_stop,
        ros2_max_age_s=ros2_max_age_s,
        audience=count,
        audience_topic=topic,
        person=person,
    )
    raise typer.Exit(run_loop(pipeline, options))
