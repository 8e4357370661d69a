"""Peak memory and time of replay and sweep as inputs grow, side by side in one run.

    python bench/memory.py [--rows 20000000] [--combinations 250000] [--baseline DIR]

- replay: `avoidctl replay LOG --out FRAMES.csv` and `--json` on a log of --rows rows
  (time_s and distance_cm, a person wandering 2-400 cm, 2.7 % blank readings);
- sweep: `avoidctl sweep` of --combinations combinations (two keys, a square grid) over
  ten minutes of log (6,000 frames), and of a million, the most a sweep allows.

Each command runs as its own process under a fresh parent, whose children's peak resident
memory (getrusage) is that command's alone. With --baseline DIR (another checkout, e.g.
a `git worktree` of an earlier commit) each row runs there too, with this interpreter,
except the million combinations (before chunking they needed about 20 GB).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
PEAK_OF = """
import resource, subprocess, sys
done = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
sys.stderr.buffer.write(done.stderr[-2000:])
print(done.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def measured(root: Path, *args: str) -> dict[str, Any]:
    """Wall time, peak RSS and exit status of ``avoidctl ARGS`` run from ``root``."""
    env = {**os.environ, "PYTHONPATH": str(root), "AVOIDCTL_CONFIG_DIR": str(root / ".no-config")}
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", PEAK_OF, sys.executable, "-m", "avoidctl", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=root,
    )
    seconds = time.perf_counter() - start
    status, kilobytes = done.stdout.split()
    return {
        "seconds": round(seconds, 1),
        "peak_mb": round(int(kilobytes) / 1024),
        "status": int(status),
        "error": done.stderr.strip().splitlines()[-1:] if status != "0" else [],
    }


def wandering_log(path: Path, rows: int, seed: int = 1) -> Path:
    """A person wandering 2-400 cm, with blank readings in bursts (2.7 % of rows)."""
    rng = random.Random(seed)
    d, blank = 200.0, 0
    with path.open("w") as handle:
        handle.write("time_s,distance_cm\n")
        for i in range(1, rows + 1):
            d = min(max(d + rng.gauss(0, 8), 2.0), 400.0)
            if blank == 0 and rng.random() < 0.0054:
                blank = rng.randint(1, 9)
            cell = "" if blank else f"{d:.1f}"
            blank = max(blank - 1, 0)
            handle.write(f"{i / 10:.1f},{cell}\n")
    return path


def grid(count: int) -> list[str]:
    """Two --param of about sqrt(count) values each."""
    side = math.isqrt(count)
    return [
        "--param",
        f"friend.tolerance=0.5:{0.5 + (side - 1) * 0.001:.3f}:0.001",
        "--param",
        f"decay=0.5:{0.5 + (side - 1) * 0.0004:.4f}:0.0004",
    ]


def rows_of(folder: Path, rows: int, combinations: int) -> list[tuple[str, list[str]]]:
    log = wandering_log(folder / "long.csv", rows)
    short = wandering_log(folder / "ten_minutes.csv", 6000, seed=2)
    replay = ["replay", str(log), "-r", "friend"]
    sweep = ["sweep", str(short), "-r", "friend", "--out", str(folder / "sweep.csv")]
    return [
        (f"replay --out, {rows:,} rows", [*replay, "--out", str(folder / "frames.csv")]),
        (f"replay --json, {rows:,} rows", [*replay, "--json"]),
        (f"sweep, {math.isqrt(combinations) ** 2:,} combinations", [*sweep, *grid(combinations)]),
        ("sweep, 1,000,000 combinations", [*sweep, *grid(1_000_000)]),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=20_000_000)
    parser.add_argument("--combinations", type=int, default=250_000)
    parser.add_argument("--baseline", type=Path, help="another checkout to run beside this one")
    parser.add_argument("--skip-million", action="store_true", help="leave out the 1M sweep")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, command in rows_of(Path(tmp), args.rows, args.combinations):
            if args.skip_million and "1,000,000" in name:
                continue
            row: dict[str, Any] = {"what": name, "now": measured(ROOT, *command)}
            if args.baseline is not None and "1,000,000" not in name:  # ~20 GB before
                row["baseline"] = measured(args.baseline.resolve(), *command)
            results.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"{'what':<36} {'now':>18} {'baseline':>18}")
    for row in results:
        cells = [
            f"{r['peak_mb']:,} MB {r['seconds']:.0f} s" + ("" if r["status"] == 0 else " (failed)")
            for r in (row["now"], row.get("baseline"))
            if r is not None
        ]
        print(f"{row['what']:<36} " + " ".join(f"{c:>18}" for c in cells))


if __name__ == "__main__":
    main()
