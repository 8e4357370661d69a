"""The wall time of `avoidctl fit`: 40 trials (random approaches written as distance logs,
observed = the model's first avoidance under known constants plus 0.15 s of noise), five
keys fitted, and two for comparison, each run as its own process (start-up included)
three times, taking the median.

    python bench/fit.py [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from test_fit import make_trials, write_table  # the tests' own trial maker

TRUE = [
    "friend.tolerance=1.1",
    "friend.decay=0.75",
    "friend.b=-0.03",
    "friend.personal_space_cm=70",
    "friend.approach_gain=0.5",
]
CASES = {  # the two-key fit is told the other three true values
    "5 keys": ["--params", "tolerance,decay,b,personal_space_cm,approach_gain"],
    "2 keys": ["--params", "tolerance,decay", *(f"--set={s}" for s in TRUE[2:])],
}
RUNS = 3


def measure(folder: Path, options: list[str]) -> dict[str, object]:
    times, out = [], {}
    for _ in range(RUNS):
        start = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-m", "avoidctl", "fit", "trials.csv", *options, "--json"],
            cwd=folder,
            capture_output=True,
            text=True,
            check=True,
        )
        times.append(time.perf_counter() - start)
        out = json.loads(done.stdout)
    return {"median_s": statistics.median(times), "runs_s": times, "fit": out}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        trials = make_trials(folder, 40, TRUE, seed=7)
        write_table(folder / "trials.csv", trials)
        frames = sum(len(d) for _, d, _, _ in trials)
        results = {case: measure(folder, options) for case, options in CASES.items()}
    if args.json:
        print(json.dumps({"trials": 40, "frames": frames, "results": results}))
        return
    print(f"40 trials, {frames:,} frames in all; the truth: {', '.join(TRUE)}")
    for case, r in results.items():
        fitted = r["fit"]["params"]  # type: ignore[index]
        shown = ", ".join(
            f"{k} {v['value']:.3g} [{v['ci'][0]:.3g}, {v['ci'][1]:.3g}]" for k, v in fitted.items()
        )
        runs = " ".join(f"{t:.2f}" for t in r["runs_s"])  # type: ignore[attr-defined]
        print(f"{case}: {r['median_s']:.2f} s (runs {runs}); {shown}")


if __name__ == "__main__":
    main()
