"""Benchmark of hot reload: what reading a large profile costs the 10 fps loop.

Two measurements, side by side in one run:

1. Strategies. A 10 fps sleep loop (absolute deadlines, as the live loop keeps them)
   runs while the same large but valid profile (~900 KB, under the 1 MiB cap) is loaded
   and built into a pipeline (a) in a thread of the loop's process, as reloads were
   before, and (b) in a child process, as `ProfileWatcher` does now; and (c) with no
   load at all. Reported: the worst lateness of a frame, and frames late by more than
   a period.
2. The real run. `avoidctl run` against the virtual devices for --seconds, once with
   no edit and once with the large profile written in mid-run; the sidecars' worst
   frame, overruns and skipped deadlines.

    python bench/reload.py [--seconds 8] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import multiprocessing
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from loop import bench_devices, machine

from avoidctl.config.pipeline import Pipeline, load
from avoidctl.errors import InputError

REPO = Path(__file__).resolve().parent.parent
PERIOD_S = 0.1


def large_profiles(folder: Path) -> dict[str, Path]:
    """Two edits near the 1 MiB cap: the default profile with a ~900 KB description
    (valid), and with a ~900 KB list under an unknown key (parsed, then rejected)."""
    text = (REPO / "personalities" / "default.yaml").read_text(encoding="utf-8")
    edits = {
        "long_description": text.replace(
            "description: >-\n", "description: >-\n  " + "word " * 180_000 + "\n", 1
        ),
        "long_list": text + "notes:\n" + "".join(f"  - {i}\n" for i in range(85_000)),
    }
    paths = {}
    for name, body in edits.items():
        paths[name] = folder / f"{name}.yaml"
        paths[name].write_text(body, encoding="utf-8")
    return paths


def _load(path: str) -> None:
    with contextlib.suppress(InputError):
        Pipeline.build(load(path))


def lateness_during(
    start_load: Callable[[], Callable[[], bool]], frames: int = 30
) -> dict[str, Any]:
    """Worst lateness of a 10 fps loop while a load started at frame 5 runs."""
    late: list[float] = []
    t0 = time.monotonic()
    running: Callable[[], bool] | None = None
    for i in range(frames):
        deadline = t0 + i * PERIOD_S
        time.sleep(max(0.0, deadline - time.monotonic()))
        late.append(time.monotonic() - deadline)
        if i == 5:
            running = start_load()
    while running is not None and running():
        time.sleep(0.01)
    return {
        "worst_late_ms": round(max(late) * 1000, 2),
        "frames_late_over_a_period": sum(x > PERIOD_S for x in late),
    }


def strategies(path: Path) -> dict[str, Any]:
    def in_thread() -> Callable[[], bool]:
        thread = threading.Thread(target=_load, args=(str(path),))
        thread.start()
        return thread.is_alive

    def in_process() -> Callable[[], bool]:
        process = multiprocessing.get_context("fork").Process(target=_load, args=(str(path),))
        process.start()
        return process.is_alive

    return {
        "no_load": lateness_during(lambda: lambda: False),
        "thread": lateness_during(in_thread),
        "child_process": lateness_during(in_process),
    }


def real_run(seconds: float, edit: Path | None) -> dict[str, Any]:
    with bench_devices() as (folder, sensor, arm):
        profile = folder / "mine.yaml"
        profile.write_text((REPO / "personalities" / "default.yaml").read_text())
        log = folder / "run.csv"
        command = [sys.executable, "-m", "avoidctl", "run", "--sensor", sensor.path]
        command += ["--arm", arm.path, "--duration", str(seconds), "--no-live"]
        command += ["--log", str(log), "--profile", str(profile), "-r", "friend", "-d", "high"]
        proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if edit is not None:
            time.sleep(seconds / 2)
            profile.write_text(edit.read_text())
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise SystemExit(f"avoidctl run failed ({proc.returncode}): {err}")
        side = json.loads(log.with_suffix(".run.json").read_text())
    t = side["timing"]
    return {
        "reloads": len(side["reloads"]),
        "frames": t["frames"],
        "worst_frame_ms": t["worst_frame_ms"],
        "overruns": t["overruns"],
        "skipped_deadlines": t["skipped_deadlines"],
        "period_error_max_ms": t["period_error_max_ms"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        paths = large_profiles(Path(folder))
        result: dict[str, Any] = {"run_without_edit": real_run(args.seconds, None)}
        for name, path in paths.items():
            result[name] = {
                "bytes": path.stat().st_size,
                "strategies": strategies(path),
                "run_with_this_edit": real_run(args.seconds, path),
            }
    if args.json:
        print(json.dumps({"machine": machine(), "reload": result}, indent=2))
        return
    print(f"machine: {machine()}")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
