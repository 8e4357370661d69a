"""Benchmark of the loop on a busy machine: `avoidctl run` beside CPU hogs.

Runs the real command against the virtual devices (as bench/loop.py does: a hand held
at 10 cm, `--no-live`) for --seconds (60 by default), one row at a time:

- idle: nothing else started by the bench;
- load: beside --hogs processes (2 by default, one per core here) spinning on the CPU,
  started before the run and killed after it;
- load, --realtime: the same, with `avoidctl run --realtime` (SCHED_FIFO where
  permitted, else a higher nice priority; the row says what the run obtained).

With --before, idle and load once more under the loop of before issue 13: one sleep to
each deadline and Python's automatic garbage collection (the ticker's wait and FrameGc
replaced in the run's process; nothing else changed). Each row reports what the run's
sidecar measured (frames, the period error |frame start - deadline| as median, p99 and
maximum, skipped deadlines, overruns), the process's CPU time from the OS (start-up
included; the final spin of each wait is in it), and every garbage collection once the
loop has started (gc.callbacks in the run's process): how many and the longest. The
1-minute load average at the start of a row is there because other work on the machine
counts too.

    python bench/load.py [--seconds 60] [--hogs 2] [--before] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from loop import bench_devices, machine

BENCH = Path(__file__).resolve().parent


@contextlib.contextmanager
def hogs(count: int) -> Iterator[None]:
    """``count`` processes spinning on the CPU for as long as the block runs."""
    spinning = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]
    try:
        time.sleep(1.0)  # let them take the cores before the run starts
        yield
    finally:
        for process in spinning:
            process.kill()
            process.wait()


def bench_run(seconds: float, *, realtime: bool = False, before: bool = False) -> dict[str, Any]:
    """One `avoidctl run` of ``seconds``: what its sidecar and its collections say."""
    with bench_devices() as (folder, sensor, arm):
        log, collections = folder / "bench.csv", folder / "gc.json"
        code = (
            f"import sys; sys.path.insert(0, {str(BENCH)!r}); import load; "
            f"load.measured_avoidctl(before={before}, collections={str(collections)!r})"
        )
        command = [sys.executable, "-c", code, "run", "--sensor", sensor.path, "--arm", arm.path]
        command += ["--duration", str(seconds), "--no-live", "--log", str(log)]
        command += ["-r", "friend", "-d", "high", *(["--realtime"] if realtime else [])]
        load_average = os.getloadavg()[0]
        with subprocess.Popen(
            command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        ) as proc:
            assert proc.stderr is not None
            stderr = proc.stderr.read()  # a few lines: it cannot fill the pipe
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            raise SystemExit(f"avoidctl run failed ({proc.returncode}): {stderr}")
        side = json.loads(log.with_suffix(".run.json").read_text())
        durations = json.loads(collections.read_text())
    t = side["timing"]
    notes = [line for line in stderr.splitlines() if "--realtime" in line]
    return {
        "frames": t["frames"],
        "expected_frames": round(seconds * 10),
        "period_error_median_ms": t["period_error_median_ms"],
        "period_error_p99_ms": t["period_error_p99_ms"],
        "period_error_max_ms": t["period_error_max_ms"],
        "skipped_deadlines": t["skipped_deadlines"],
        "overruns": t["overruns"],
        "worst_frame_ms": t["worst_frame_ms"],
        "process_cpu_share_of_core": (usage.ru_utime + usage.ru_stime) / seconds,
        "gc_in_loop": len(durations),
        "gc_in_loop_longest_ms": 1000 * max(durations, default=0.0),
        "realtime": side.get("realtime"),
        "note": notes[0] if notes else "",
        "load_average_at_start": load_average,
    }


def measured_avoidctl(*, before: bool, collections: str) -> None:
    """`avoidctl` (its arguments after ``-c CODE``), the duration of every garbage
    collection from the loop's first wait to its end written to ``collections`` (JSON);
    with ``before``, the loop's wait and garbage collection as they were before the
    precise wait and FrameGc."""
    from avoidctl.cli import main
    from avoidctl.live import run, timing

    durations: list[float] = []
    began = [0.0]
    looping = [False]  # from the loop's first wait until it returns
    loop, wait = run._loop, (_wait_before if before else timing.Ticker.wait)

    def measured_loop(*args: Any) -> tuple[int, str]:
        looping[0] = True
        try:
            return loop(*args)
        finally:
            looping[0] = False

    def measured_wait(self: timing.Ticker) -> tuple[float, float]:
        if looping[0] and collected not in gc.callbacks:
            gc.callbacks.append(collected)
        return wait(self)

    def collected(phase: str, _info: dict[str, int]) -> None:
        if phase == "start":
            began[0] = time.perf_counter()
        elif looping[0]:
            durations.append(time.perf_counter() - began[0])

    setattr(run, "_loop", measured_loop)  # noqa: B010 (the names run.py looks up)
    setattr(timing.Ticker, "wait", measured_wait)  # noqa: B010
    if before:
        setattr(run, "FrameGc", _AutomaticGc)  # noqa: B010
    sys.argv = ["avoidctl", *sys.argv[1:]]
    try:
        main()
    finally:
        Path(collections).write_text(json.dumps(durations))


def _wait_before(self: Any) -> tuple[float, float]:
    """Ticker.wait before issue 13: one sleep for the whole time to the deadline."""
    self.index += 1
    deadline = self.t0 + self.index * self.period_s
    now = time.monotonic()
    if now < deadline:
        time.sleep(deadline - now)
        now = time.monotonic()
    elif now - deadline > self.period_s:
        behind = int((now - deadline) / self.period_s)
        self.skipped += behind
        self.index += behind
        deadline = self.t0 + self.index * self.period_s
    return deadline, now


class _AutomaticGc:
    """FrameGc's place taken by Python's own collector, running whenever it decides."""

    def start(self) -> None:
        return None

    def stop(self) -> None:
        return None

    def between_frames(self, slack_s: float) -> None:
        return None


ROWS = [
    ("idle", {"load": False, "realtime": False, "before": False}),
    ("load", {"load": True, "realtime": False, "before": False}),
    ("load, --realtime", {"load": True, "realtime": True, "before": False}),
]
BEFORE_ROWS = [
    ("idle, before", {"load": False, "realtime": False, "before": True}),
    ("load, before", {"load": True, "realtime": False, "before": True}),
]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--hogs", type=int, default=2)
    parser.add_argument("--before", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results: dict[str, dict[str, Any]] = {}
    for name, row in [*(BEFORE_ROWS if args.before else []), *ROWS]:
        with hogs(args.hogs if row["load"] else 0):
            results[name] = bench_run(args.seconds, realtime=row["realtime"], before=row["before"])
    if args.json:
        summary = {"machine": machine(), "seconds": args.seconds, "rows": results}
        print(json.dumps(summary, indent=2))
        return
    print(f"machine: {machine()}; {args.seconds:g} s a row, {args.hogs} hogs under load")
    print(
        "| row | frames | period error median / p99 / max | skipped | overruns "
        "| process CPU | gc in the loop: count, longest | priority | load average |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, r in results.items():
        print(
            f"| {name} | {r['frames']} of {r['expected_frames']} "
            f"| {r['period_error_median_ms']:.2f} / {r['period_error_p99_ms']:.2f} / "
            f"{r['period_error_max_ms']:.1f} ms | {r['skipped_deadlines']} | {r['overruns']} "
            f"| {100 * r['process_cpu_share_of_core']:.1f} % of a core "
            f"| {r['gc_in_loop']}, {r['gc_in_loop_longest_ms']:.2f} ms "
            f"| {r['realtime'] or 'normal'} | {r['load_average_at_start']:.1f} |"
        )
    for name, r in results.items():
        if r["note"]:
            print(f"{name}: {r['note']}")


if __name__ == "__main__":
    main()
