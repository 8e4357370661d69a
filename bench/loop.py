"""Benchmark of `avoidctl run`: the 10 fps loop against the virtual devices.

Runs the real command as a separate process for --seconds (60 by default) with a hand
held at 10 cm (so endurance and avoidance both stream targets), then reports what the
run's sidecar measured: frames, period error, overruns, sensor-read-to-command latency,
CPU per frame, plus the process's whole CPU time from the OS; and what the loop's
running figures cost per frame after a thousand and after a million frames.

    python bench/loop.py [--seconds 60] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.live.timing import Timing

NEUTRAL = [0.0, -10.0, -50.0, -30.0, 0.0, 0.0]


@contextlib.contextmanager
def bench_devices() -> Iterator[tuple[Path, VirtualArduino, VirtualMyCobot]]:
    """A scratch folder, and a virtual Arduino (a hand held at 10 cm for 20 s, so targets
    stream every frame) and a virtual myCobot at neutral."""
    scene: list[float | None] = [400.0] * 20 + [10.0] * 200 + [400.0] * 50
    with (
        tempfile.TemporaryDirectory() as folder,
        VirtualArduino(scene) as sensor,
        VirtualMyCobot(angles=NEUTRAL) as arm,
    ):
        yield Path(folder), sensor, arm


def bench_loop(seconds: float) -> dict[str, Any]:
    with bench_devices() as (folder, sensor, arm):
        log = folder / "bench.csv"
        command = [
            sys.executable,
            "-m",
            "avoidctl",
            "run",
            "--sensor",
            sensor.path,
            "--arm",
            arm.path,
            "--duration",
            str(seconds),
            "--no-live",
            "--log",
            str(log),
            "-r",
            "friend",
            "-d",
            "high",
        ]
        proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            raise SystemExit(
                f"avoidctl run failed ({proc.returncode}): {proc.stderr.read().decode()}"
            )
        side = json.loads(log.with_suffix(".run.json").read_text())
        sends = len(arm.sent_targets())
    t = side["timing"]
    return {
        "seconds": seconds,
        "frames": t["frames"],
        "expected_frames": round(seconds * 10),
        "achieved_hz": t["achieved_hz"],
        "period_error_median_ms": t["period_error_median_ms"],
        "period_error_p99_ms": t["period_error_p99_ms"],
        "period_error_max_ms": t["period_error_max_ms"],
        "overruns": t["overruns"],
        "worst_frame_ms": t["worst_frame_ms"],
        "latency_p50_ms": t["latency_p50_ms"],
        "latency_p99_ms": t["latency_p99_ms"],
        "loop_cpu_per_frame_ms": t["cpu_per_frame_ms"],
        "loop_cpu_share_of_core": t["cpu_share_of_core"],
        "process_cpu_s": usage.ru_utime + usage.ru_stime,
        "process_cpu_share_of_core": (usage.ru_utime + usage.ru_stime) / seconds,
        "arm_sends": sends,
        "avoidances": side["avoidances"],
    }


def figures_cost_us(frames_before: int, samples: int = 2000) -> float:
    """What the loop's figures cost per frame (Timing.add plus the live panel's reads of
    the rate and the worst frame) once ``frames_before`` frames have been added."""
    timing = Timing()
    for k in range(frames_before):
        timing.add(k * 0.1, k * 0.1 + 0.0005, k * 0.1 + 0.002, 0.001, 0.0003)
    t0 = time.perf_counter()
    for k in range(frames_before, frames_before + samples):
        timing.add(k * 0.1, k * 0.1 + 0.0005, k * 0.1 + 0.002, 0.001, 0.0003)
        timing.achieved_hz()
        timing.worst_ms()
    return (time.perf_counter() - t0) / samples * 1e6


def bench_figures() -> dict[str, float]:
    """The per-frame cost of the figures after a thousand frames and after a million
    (28 hours at 10 fps), measured side by side: it must not grow with the run."""
    early, late = figures_cost_us(1_000), figures_cost_us(1_000_000)
    return {"per_frame_us_at_1e3": early, "per_frame_us_at_1e6": late, "ratio": late / early}


def machine() -> str:
    return (
        f"{platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, {platform.system()}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = {**bench_loop(args.seconds), **bench_figures()}
    if args.json:
        print(json.dumps({"machine": machine(), "loop": result}, indent=2))
        return
    print(f"machine: {machine()}")
    for key, value in result.items():
        print(f"  {key:28s} {value:.3f}" if isinstance(value, float) else f"  {key:28s} {value}")


if __name__ == "__main__":
    main()
