"""Every benchmark figure of avoidctl in one table, measured side by side in one run.

    python bench/run.py [--quick] [--json]

- loop: `avoidctl run` for 60 s against the virtual devices (bench/loop.py);
- replay: frames per second of `avoidctl replay LOG --out FRAMES.csv` on a 1,000,000-frame
  log, next to a plain baseline in the same run: the stdlib csv module and the two
  equations (n = a*exp(b*d), s = n + c*s) in a Python loop, also writing a CSV (each
  three times, taking turns; the medians);
- startup: `avoidctl --help` against `python -c "import typer, rich"`;
- sweep: the cost of one combination in `avoidctl sweep` (10,000 combinations over an
  hour of log) against one `avoidctl replay` of the same log.

Each command runs as its own process, so start-up is included wherever a user pays it.
--quick shrinks every size (loop 5 s, 100,000 frames, 1,000 combinations) to finish in
about half a minute.
"""

from __future__ import annotations

import argparse
import compileall
import json
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from loop import bench_loop, machine

BASELINE = r"""
import csv, math, sys
a, b, c, space = 0.5059644256269408, -0.02350018146228678, 0.7, 76.0
s = 0.0
with open(sys.argv[1], newline="") as src, open(sys.argv[2], "w", newline="") as dst:
    rows = csv.reader(src)
    next(rows)
    out = csv.writer(dst)
    out.writerow(["frame", "n", "s"])
    for frame, row in enumerate(rows, 1):
        d = float(row[0]) if row and row[0] else 700.0
        n = a * math.exp(b * d) if d < space else 0.0
        s = n + c * s
        out.writerow([frame, repr(n), repr(s)])
"""


def write_log(path: Path, frames: int, seed: int = 1) -> Path:
    rng = random.Random(seed)
    d = 300.0
    with path.open("w") as handle:
        handle.write("distance_cm\n")
        for _ in range(frames):
            d = min(max(d + rng.gauss(0, 6), 3.0), 420.0)
            handle.write(f"{d:.1f}\n")
    return path


def timed(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


AVOIDCTL = [sys.executable, "-m", "avoidctl"]


def bench_replay(folder: Path, frames: int, runs: int) -> dict[str, Any]:
    """Each command ``runs`` times, taking turns, and the median of each: one slow run
    of either (the machine busy elsewhere) does not decide the ratio."""
    log = write_log(folder / "replay.csv", frames)
    ours_runs, base_runs = [], []
    for _ in range(runs):
        out = str(folder / "ours.csv")
        ours_runs.append(timed([*AVOIDCTL, "replay", str(log), "-r", "friend", "--out", out]))
        base_runs.append(timed([sys.executable, "-c", BASELINE, str(log), str(folder / "b.csv")]))
    ours, base = statistics.median(ours_runs), statistics.median(base_runs)
    return {
        "frames": frames,
        "runs": runs,
        "avoidctl_s": ours,
        "baseline_s": base,
        "avoidctl_fps": frames / ours,
        "baseline_fps": frames / base,
        "ratio_vs_baseline": base / ours,
    }


def bench_startup(runs: int) -> dict[str, Any]:
    script = Path(sys.executable).with_name("avoidctl")
    command = [str(script)] if script.exists() else AVOIDCTL
    ours, base = [], []
    for _ in range(runs):  # taking turns, so a drift in the machine's speed hits both
        ours.append(timed([*command, "--help"]))
        base.append(timed([sys.executable, "-c", "import typer, rich"]))
    return {
        "runs": runs,
        "avoidctl_help_ms": 1000 * statistics.median(ours),
        "import_typer_rich_ms": 1000 * statistics.median(base),
        "ratio": statistics.median(ours) / statistics.median(base),
    }


def bench_sweep(folder: Path, frames: int, combinations: int) -> dict[str, Any]:
    log = write_log(folder / "hour.csv", frames, seed=2)
    side = round(combinations**0.5)
    step_t, step_c = 1.0 / side, 0.45 / side
    sweep = timed(
        [
            *AVOIDCTL,
            "sweep",
            str(log),
            "-r",
            "friend",
            "--param",
            f"friend.tolerance=0.5:{0.5 + step_t * (side - 1):.6f}:{step_t:.6f}",
            "--param",
            f"decay=0.5:{0.5 + step_c * (side - 1):.6f}:{step_c:.6f}",
            "--out",
            str(folder / "sweep.csv"),
        ]
    )
    rows = sum(1 for _ in (folder / "sweep.csv").open()) - 1
    one = timed([*AVOIDCTL, "replay", str(log), "-r", "friend", "--json"])
    return {
        "log_frames": frames,
        "combinations": rows,
        "sweep_s": sweep,
        "per_combination_ms": 1000 * sweep / rows,
        "one_replay_s": one,
        "replay_over_combination_ratio": one / (sweep / rows),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="reduced sizes, about half a minute")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    quick = args.quick
    # bytecode for avoidctl, as an installed wheel has it: a checkout run with
    # PYTHONDONTWRITEBYTECODE would otherwise compile every module at every start
    compileall.compile_dir(str(Path(__file__).resolve().parent.parent / "avoidctl"), quiet=1)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        # start-up first: after the replays, the kernel writing their hundreds of MB
        # back to disk slows every process start for a while
        startup = bench_startup(5 if quick else 15)
        results = {
            "machine": machine(),
            "quick": quick,
            "loop": bench_loop(5.0 if quick else 60.0),
            "replay": bench_replay(folder, 100_000 if quick else 1_000_000, 1 if quick else 3),
            "startup": startup,
            "sweep": bench_sweep(folder, 36_000, 1_000 if quick else 10_000),
        }
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"machine: {results['machine']}{'  (quick)' if quick else ''}")
    for section in ("loop", "replay", "startup", "sweep"):
        print(section)
        for key, value in results[section].items():
            print(
                f"  {key:30s} {value:.3f}" if isinstance(value, float) else f"  {key:30s} {value}"
            )


if __name__ == "__main__":
    main()
