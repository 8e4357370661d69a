"""Latency of ROS 2 through avoidctl: a sensor_msgs/Range message in, the joint targets
of the frame that used it out on /avoidctl/joint_targets; and the arm's measured angles
out on /joint_states.

Runs `avoidctl run --sensor ros2:/hand_range --ros2` (a real process, the virtual myCobot
at neutral, `--no-live`) for --seconds (60 by default) on the loopback (CYCLONEDDS_URI:
avoidctl.devices.ros2.dds.LOOPBACK_URI). This process publishes Range at --rate Hz on
average (30: a time-of-flight node's pace; each interval drawn from 0.5-1.5 periods, so
messages fall at every phase of the frames), each message with a distance of its own, and takes the
run's JointState messages as they arrive (a DDS listener notes the wall-clock time).
The frame log says which message each frame used (its distance_raw_cm); the JointState
of that frame has the frame's stamp. Two figures, p50 / p99 / max in ms:

- in -> out: from publishing the Range to receiving the targets of the frame that used
  it (the newest at the frame's start). It includes the message's wait for that start:
  up to one interval between messages at this rate, up to a frame (100 ms) for a source
  slower than 10 Hz;
- frame -> out: from the frame's start (its stamp) to receiving its targets: the step,
  the arm's command, the log and the five publications;
- joint_states: from asking the arm for its angles (the JointState's stamp; asked between
  frames) to receiving them on /joint_states: the arm's answer, its wait for the next
  frame, which takes it in and publishes it (up to a frame, 100 ms).

    python bench/ros2_latency.py [--seconds 60] [--rate 30] [--json]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from avoidctl.devices.ros2.dds import LOOPBACK_URI, participant
from avoidctl.devices.virtual.mycobot import VirtualMyCobot

DOMAIN = 211
NEUTRAL = [0.0, -10.0, -50.0, -30.0, 0.0, 0.0]


def bench(seconds: float, rate_hz: float) -> dict[str, Any]:
    os.environ["CYCLONEDDS_URI"] = LOOPBACK_URI
    load = os.getloadavg()[0]
    from cyclonedds.core import Listener, Policy, Qos
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    from avoidctl.devices.ros2.messages import JointState, Range

    dds = participant(DOMAIN)
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(100))
    writer = DataWriter(dds, Topic(dds, "rt/hand_range", Range), qos=reliable)
    received: dict[int, int] = {}  # a frame's stamp (ns) -> when its targets arrived (ns)
    measured: dict[int, int] = {}  # a measurement's stamp (ns) -> when it arrived (ns)

    def noting(into: dict[int, int]) -> Listener:
        def arrived(reader: DataReader[JointState]) -> None:
            now = time.time_ns()
            for sample in reader.take(N=100):
                if isinstance(sample, JointState):
                    into[sample.header.stamp.sec * 10**9 + sample.header.stamp.nanosec] = now

        return Listener(on_data_available=arrived)

    readers = [
        DataReader(dds, Topic(dds, name, JointState), qos=reliable, listener=noting(into))
        for name, into in (("rt/avoidctl/joint_targets", received), ("rt/joint_states", measured))
    ]
    sent: dict[float, int] = {}  # a message's distance (float32, in cm) -> when published
    with tempfile.TemporaryDirectory() as folder, VirtualMyCobot(angles=NEUTRAL) as arm:
        log = Path(folder) / "bench.csv"
        command = [sys.executable, "-m", "avoidctl", "run", "--sensor", "ros2:/hand_range"]
        command += ["--arm", arm.path, "--ros2", "--ros2-domain", str(DOMAIN), "--no-live"]
        command += ["--duration", str(seconds), "--log", str(log), "-r", "friend", "-d", "high"]
        env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(Path(folder) / "config")}
        proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        # intervals drawn around the period, so messages fall at every phase of the frames
        # (at exactly 30 Hz they would keep one phase to the 10 fps loop the whole run)
        gaps = np.random.default_rng(18).uniform(0.5, 1.5, size=int(seconds * rate_hz * 3))
        index = 0
        due = time.monotonic()
        while proc.poll() is None:
            metres = np.float32(0.2 + (index % 4000) * 1e-4)  # each message its own distance
            sent[float(metres) * 100] = time.time_ns()
            writer.write(Range(min_range=0.02, max_range=4.0, range=float(metres)))
            due += gaps[index % len(gaps)] / rate_hz
            index += 1
            time.sleep(max(0.0, due - time.monotonic()))
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise SystemExit(f"the run failed ({proc.returncode}): {err.decode()[-2000:]}")
        with log.open(newline="") as handle:
            frames = list(csv.DictReader(handle))
        sidecar = json.loads(log.with_suffix(".run.json").read_text())
    del readers
    stamps = sorted(received)
    # frame k's stamp is the first received stamp plus the log's time since that frame
    first_k = len(frames) - len(stamps)
    in_out, frame_out = [], []
    for stamp, row in zip(stamps, frames[first_k:], strict=True):
        frame_out.append((received[stamp] - stamp) / 1e6)
        if row["distance_raw_cm"]:
            in_out.append((received[stamp] - sent[float(row["distance_raw_cm"])]) / 1e6)
    return {
        "load_average_1m_at_start": load,
        "seconds": seconds,
        "rate_hz": rate_hz,
        "messages_sent": index,
        "frames": len(frames),
        "frames_received": len(stamps),
        "frames_with_a_reading": len(in_out),
        "in_to_out_ms": _figures(in_out),
        "frame_to_out_ms": _figures(frame_out),
        "joint_states_received": len(measured),
        "joint_states_ms": _figures([(at - stamp) / 1e6 for stamp, at in measured.items()]),
        "loop_period_error_p99_ms": sidecar["timing"]["period_error_p99_ms"],
    }


def _figures(values_ms: list[float]) -> dict[str, float]:
    data = np.array(values_ms)
    return {
        "p50": float(np.percentile(data, 50)),
        "p99": float(np.percentile(data, 99)),
        "max": float(data.max()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--rate", type=float, default=30.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = bench(args.seconds, args.rate)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    for key, value in result.items():
        if isinstance(value, dict):
            value = " / ".join(f"{name} {x:.2f}" for name, x in value.items())
        print(f"  {key:26s} {value}")


if __name__ == "__main__":
    main()
