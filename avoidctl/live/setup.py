"""What a run is given and what it finds before its first frame: its options, the ports of
its sensor and arm (real, found by USB, or virtual with --sim), and the sensor's
calibration."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avoidctl.analysis.replay.summary import Summary
from avoidctl.config.pipeline import Pipeline
from avoidctl.config.profile import Clamp
from avoidctl.config.sensors import fusion_of
from avoidctl.devices.foxglove_sink import FoxgloveSink
from avoidctl.devices.ros2.audience import Ros2Audience
from avoidctl.devices.ros2.dds import domain_id
from avoidctl.devices.ros2.node import Ros2Node
from avoidctl.devices.ros2.sink import Ros2FrameSink
from avoidctl.devices.ros2.source import (
    DEFAULT_MAX_AGE_S,
    SCHEME,
    RangeReader,
    Ros2Range,
    is_ros2,
)
from avoidctl.devices.ros2.stop import Ros2Stop
from avoidctl.devices.sensor import Sensor, SensorLost, detect_port
from avoidctl.errors import InputError, Problem
from avoidctl.live.ros2_node import NodeRun
from avoidctl.records import ros2_names
from avoidctl.records.ros2_topics import Distro, ros2_distro
from avoidctl.step.fusion import Fusion
from avoidctl.step.names import PI_ARM_PORT

Source = Sensor | Ros2Range  # where a run's distances come from


@dataclass
class RunOptions:
    sensor: str | None = None
    sensor_baud: int = 115200
    arm: str = PI_ARM_PORT
    arm_baud: int = 1_000_000
    duration_s: float | None = None
    log: Path | None = None
    live: bool = True
    sim: bool = False
    overrides: list[str] = field(default_factory=list)
    calibration: str | None = None  # a file, "none", or None for the sensor's saved one
    force_calibration: bool = False  # use one unlike any HC-SR04's (warned, recorded)
    sensor_reconnect_s: float = 3.0
    arm_reply_timeout_s: float = 1.0
    realtime: bool = False  # SCHED_FIFO, else a higher nice priority (avoidctl.live.realtime)
    command_line: list[str] = field(default_factory=lambda: list(sys.argv))
    audience: int = 0  # how many people watch: the start value; keys 0-9 change it live
    person: str | None = None  # whose long-term strain to start from and keep (--person)
    audience_topic: str | None = None  # ros2:/TOPIC: the audience from a person tracker
    # checked at each frame: (time_s, the frames so far, end key pressed) -> why the run
    # ends now, or None (a study's trial ends: after the first avoidance, on a key)
    ends: Callable[[float, Summary, bool], str | None] | None = None
    sidecar: dict[str, Any] = field(default_factory=dict)  # more fields for it (a study's)
    ros2: bool = False  # publish each frame on ROS 2 topics (avoidctl.devices.ros2.sink)
    ros2_domain: int | None = None  # None: ROS_DOMAIN_ID, else 0
    ros2_distro: str | None = None  # the peers' ROS 2 release; None: ROS_DISTRO, else jazzy
    foxglove: str | None = None  # HOST:PORT to serve each frame to Foxglove on
    ros2_name: str | None = None  # the node's name; None: avoidctl
    ros2_namespace: str | None = None  # the node's namespace; None: /
    ros2_stop: str = ros2_names.STOP  # the stop input's topic
    ros2_max_age_s: float = DEFAULT_MAX_AGE_S  # a Range stamped further from now is stale


def node_of(options: RunOptions) -> ros2_names.NodeName:
    """The run's node in the ROS graph, its names checked."""
    return ros2_names.node_name(options.ros2_name, options.ros2_namespace)


def on_ros2(options: RunOptions) -> bool:
    """The run meets ROS 2 (it publishes, or reads a topic), and so is a node."""
    return options.ros2 or is_ros2(options.sensor) or options.audience_topic is not None


def calibrated(
    pipeline: Pipeline, options: RunOptions, port: str, serial_number: str | None
) -> tuple[Pipeline, dict[str, Any] | None]:
    """The pipeline with the sensor's calibration applied before the clamp: the file given,
    none, or the one saved for this sensor (by USB serial number, else by port), checked."""
    from avoidctl.config import calibration as cal

    if options.calibration == "none" or (options.sim and options.calibration is None):
        return pipeline, None  # a virtual sensor has no saved calibration of its own
    if is_ros2(port) and options.calibration is None:
        return pipeline, None  # a ROS 2 node publishes its readings calibrated
    given = options.calibration
    path = Path(given) if given else cal.find_for(serial_number, port, notify=say)
    if path is None:
        return pipeline, None
    found, doubts = cal.applied(path, options.force_calibration)
    for doubt in doubts:
        say(f"warning: {doubt}; used all the same (--force-calibration)")
    setup, rel, dom = pipeline.setup, pipeline.relationship, pipeline.dominance
    rebuilt = Pipeline.build(setup, rel, dom, (found.scale, found.offset_cm))
    record = {"path": str(path), "scale": found.scale, "offset_cm": found.offset_cm}
    return rebuilt, record | ({"forced": [str(d) for d in doubts]} if doubts else {})


def ports(pipeline: Pipeline, options: RunOptions, sims: list[Any]) -> tuple[str, str | None, str]:
    if options.sim:
        from avoidctl.devices.virtual.arduino import VirtualArduino
        from avoidctl.devices.virtual.mycobot import VirtualMyCobot
        from avoidctl.devices.virtual.scenes import approach

        fusion = fusion_of(pipeline.setup.loaded.profile.sensors)
        count = 1 if fusion is None else fusion.count  # the profile's sensors, as a line
        arduino = VirtualArduino(approach(), sensors=count, noise=True).start()
        cobot = VirtualMyCobot(angles=list(pipeline.setup.loaded.profile.robot.neutral_deg)).start()
        sims.extend([arduino, cobot])
        return arduino.path, None, cobot.path
    if is_ros2(options.sensor):
        return str(options.sensor), None, options.arm
    from avoidctl.config.calibration import serial_number_of

    port, serial_number = (options.sensor, None) if options.sensor else detect_port()
    if options.arm != "none" and os.path.realpath(port) == os.path.realpath(options.arm):
        raise InputError(
            Problem(
                f"--sensor and --arm are the same port ({port}): the Arduino and the arm "
                "each have their own (avoidctl doctor lists them)",
                field="--arm",
            )
        )
    return port, serial_number or serial_number_of(port), options.arm


def open_sensor(
    options: RunOptions,
    port: str,
    serial_number: str | None,
    fusion: Fusion | None = None,
    nobody_cm: float = Clamp().above_max_cm,
) -> Source:
    """The run's distance source, opened: the Arduino on its port (with a ``fusion``, its
    sensors read and fused), or a ROS 2 topic (one reading a frame; +Inf, nobody there,
    read as ``nobody_cm``: the clamp's above_max_cm)."""
    sensor: Source
    if is_ros2(port) and fusion is not None:
        why = "a ROS 2 topic gives one reading a frame; the profile's sensors section is for "
        raise InputError(Problem(why + "an Arduino with several sensors", field="--sensor"))
    if is_ros2(port):
        topic = node_of(options).resolve(port.removeprefix(SCHEME), "--sensor")
        reader = RangeReader(nobody_cm=nobody_cm, max_age_s=options.ros2_max_age_s)
        options.sidecar["ros2_max_age_s"] = options.ros2_max_age_s
        domain, distro = domain_id(options.ros2_domain), distro_of(options)
        sensor = Ros2Range(SCHEME + topic, domain, distro, reader, say)
    else:
        sensor = Sensor(port, options.sensor_baud, fusion)
        sensor.serial_number = serial_number
    sensor.open()
    return sensor


def first_contact(sensor: Source, wait_s: float) -> None:
    """The sensor's first lines checked before the arm is touched: silent (exit 3), or
    lines the profile cannot read (another number of values, none a reading: exit 2)."""
    found = sensor.first_contact(wait_s)
    if found.ok:
        return
    if not sensor.first_heard:
        raise SensorLost(found.line())
    raise InputError(Problem(found.line(), field="--sensor"))


def open_node(
    options: RunOptions, pipeline: Pipeline, sensor: Source, arm_port: str
) -> NodeRun | None:
    """On ROS 2, the run's node: with --ros2, the publishers of each frame and of the
    robot (the Range's limits are the clamp's); its stop input; and, once they all exist,
    the node announced with them (the sensor's and the audience's readers are made
    before). Off ROS 2, None."""
    if not on_ros2(options):
        return None
    node = node_of(options)
    domain, distro = domain_id(options.ros2_domain), distro_of(options)
    sink = None
    if options.ros2:
        params = pipeline.params
        profile = pipeline.setup.loaded.profile
        sensors = profile.sensors.specs() if profile.sensors is not None else ()
        sink = Ros2FrameSink(
            domain,
            node,
            (params.min_cm, params.max_cm),
            distro,
            profile.robot.sensor_mount,
            [s.name for s in sensors],
        )
        say(
            f"publishing each frame on ROS 2 domain {domain} ({distro.name}'s layouts) as "
            f"node {node.full}: {', '.join(sink.topics)}"
        )
    stop = Ros2Stop(domain, node.resolve(options.ros2_stop, "--ros2-stop"))
    announced = Ros2Node(domain, node, distro)
    announced.announce()
    say(f"ROS 2 node {node.full}: std_msgs/Empty on {stop.topic} stops the run")
    return NodeRun(announced, stop, sink, sensor.port, arm_port, sensor.reader.stats)


def open_foxglove(options: RunOptions, pipeline: Pipeline) -> FoxgloveSink | None:
    """With --foxglove, the WebSocket server of each frame; the ranges' limits are the
    clamp's."""
    if options.foxglove is None:
        return None
    params = pipeline.params
    sink = FoxgloveSink(options.foxglove, (params.min_cm, params.max_cm))
    say(
        f"serving each frame to Foxglove on {sink.url} (in the app: Open connection, "
        "Foxglove WebSocket; the layout foxglove/avoidctl-layout.json shows them)"
    )
    return sink


def distro_of(options: RunOptions) -> Distro:
    """The ROS 2 release whose layouts the run's Range messages have, noted for the sidecar
    (written once the sensor and sink are open): a log says what its peers could read."""
    distro = ros2_distro(options.ros2_distro)
    options.sidecar["ros2_distro"] = distro.name
    return distro


def open_audience(options: RunOptions) -> Ros2Audience | None:
    """With ``--audience ros2:/TOPIC``, the subscription that keeps the audience current."""
    if options.audience_topic is None:
        return None
    topic = node_of(options).resolve(options.audience_topic.removeprefix(SCHEME), "--audience")
    listener = Ros2Audience(SCHEME + topic, domain_id(options.ros2_domain))
    listener.open()
    say(f"the audience from {listener.topic} ({listener.kind})")
    return listener


def say(message: str) -> None:
    """A line on standard error, if there still is one (SIGHUP may have closed it)."""
    with contextlib.suppress(OSError):
        print(f"avoidctl: {message}", file=sys.stderr, flush=True)
