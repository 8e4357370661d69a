"""The time and peak memory of `avoidctl fit` against the number of trials: 1,000, 5,000
and 20,000 trials of about a second and a half each (a hand coming in to 5-35 cm and
staying; observed = the model's first avoidance under known constants plus 0.15 s of
noise), tolerance and decay fitted on the default grid (4,096 points, then 4,225 on the
fine grid). Each fit runs as its own process under a fresh parent, whose children's peak
resident memory (getrusage) is the fit's alone, with --workers 1 (a pool's workers would
be processes of their own: with ``--workers 1,2`` each size is also fitted on 2, in turn,
and that row's peak is the parent's only; tests/test_workers.py checks the answers are
the same); the machine's load is printed beside each row, as a busy machine slows every
figure.

    python bench/fit_scale.py [--trials 1000,5000,20000] [--grid 4096] [--workers 1] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from loop import machine
from memory import PEAK_OF
from test_fit_optimum import first_avoidance_s

ROOT = Path(__file__).resolve().parent.parent
TRUE = ["friend.tolerance=1.1", "friend.decay=0.75"]
LIMIT_MB = 1024
NOISE_S = 0.15


def write_trials(folder: Path, count: int, seed: int = 1) -> None:
    """``count`` short approaches as distance logs, and their trials table."""
    rng = random.Random(seed)
    rows = []
    for i in range(count):
        near = rng.uniform(5, 35)
        way = [120.0, 90.0, 60.0, 40.0]
        distances = [*way, *[round(near, 1)] * rng.randint(6, 10), 120.0]
        name = f"{i:05d}.csv"
        (folder / name).write_text("distance_cm\n" + "\n".join(map(repr, distances)) + "\n")
        t = first_avoidance_s(distances, TRUE)
        end = len(distances) / 10
        observed = "" if t is None else f"{min(max(t + rng.gauss(0, NOISE_S), 0.0), end):.3f}"
        rows.append(f"{name},{observed}")
    (folder / "trials.csv").write_text("log,observed_avoid_s\n" + "\n".join(rows) + "\n")


def measured(folder: Path, grid: int, workers: int) -> dict[str, Any]:
    """Wall time, peak RSS and the result of one fit of ``folder``'s trials."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "AVOIDCTL_CONFIG_DIR": str(folder)}
    fit = ["fit", "trials.csv", "-r", "friend", "--params", "tolerance,decay"]
    fit += ["--workers", str(workers), "--grid", str(grid)]
    load = os.getloadavg()[0]
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", PEAK_OF, sys.executable, "-m", "avoidctl", *fit, "--json"],
        capture_output=True,
        text=True,
        env=env,
        cwd=folder,
    )
    seconds = time.perf_counter() - start
    lines = done.stdout.strip().splitlines()
    status, kilobytes = lines[-1].split()
    return {
        "seconds": round(seconds, 1),
        "peak_mb": round(int(kilobytes) / 1024),
        "status": int(status),
        "load_before": round(load, 1),
        "load_after": round(os.getloadavg()[0], 1),
        "error": done.stderr.strip().splitlines()[-1:] if status != "0" else [],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", default="1000,5000,20000")
    parser.add_argument("--grid", type=int, default=4096, help="the fit's --grid")
    parser.add_argument("--workers", default="1", help="the fit's --workers, each in turn")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    counts = [int(c) for c in args.trials.split(",")]
    ways = [int(w) for w in args.workers.split(",")]
    results: dict[str, dict[str, Any]] = {}
    if not args.json:
        print(f"machine: {machine()}; the truth: {', '.join(TRUE)}; --grid {args.grid}")
        print(
            f"{'trials':>7}  {'workers':>7}  {'time':>8}  {'peak RSS':>9}  "
            f"{'load (1 min)':>14}  exit"
        )
    for count in counts:
        with tempfile.TemporaryDirectory() as tmp:
            write_trials(Path(tmp), count)
            for workers in ways:
                results[f"{count} on {workers}"] = measured(Path(tmp), args.grid, workers)
        for workers in ways if not args.json else []:
            r = results[f"{count} on {workers}"]
            print(
                f"{count:>7,}  {workers:>7}  {r['seconds']:>6.1f} s  {r['peak_mb']:>6,} MB  "
                f"{r['load_before']:>5} -> {r['load_after']:<5}  {r['status']}"
                + (f"  {r['error'][0]}" if r["error"] else "")
                + ("" if r["peak_mb"] < LIMIT_MB else f"  over {LIMIT_MB} MB")
            )
    if args.json:
        print(json.dumps({"machine": machine(), "results": results}))


if __name__ == "__main__":
    main()
