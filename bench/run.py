"""Every benchmark figure of avoidctl in one table, each against a baseline that computes the
same figures, measured side by side in one run.

    python bench/run.py [--quick] [--json] [--before DIR] [--loop]

The logs look like a real HC-SR04 session (a person wandering 2-400 cm, about 26 % of the
frames inside the friend's personal space, 2.7 % blank readings in bursts). Each baseline
prints exactly what avoidctl prints (the bench checks it byte for byte before it times
anything; avoidctl may print more figures), so a ratio compares like with like:

- replay --json, 1M frames: the plainest stdlib loop (csv, then one for loop: clamp, hold,
  n, s, the phases and avoidance windows, the summary), each as a whole process;
- replay in process: ``avoidctl.analysis.replay.stepping.replay`` against the same loop's function;
- replay --json and --out, 10M frames: a compiled loop (numba) reading the bytes, with
  pyarrow's CSV writer for --out (only when numba and pyarrow are installed; ``--big``);
- sweep 100 x 100 over an hour: one numpy loop over the frames with every combination as
  a vector, writing the same CSV, whole process against whole process, and in process;
- tiny replay (a 90-frame log): against a minimal typer command that reads the file;
- start-up: ``avoidctl --help`` against ``python -c "import typer, rich"`` (measured first:
  right after the big replays, the kernel writing their output back slows every start);
- on every core (``--workers``): the sweep of 100 x 100 over an hour, and a fit of 40
  trials, on 2 workers against 1, and on a LocalCluster of two worker processes
  (``--scheduler``, when dask.distributed is installed), the same bytes out each way;
  beside them, in the same turns, what the machine gives two processes ("machine": a
  plain loop in one process against its halves in two at once, 2.0 on two free cores);
  ``--workers-only`` runs only these.

Ratios are avoidctl / baseline (below 1: avoidctl is quicker), medians of repetitions
taken in turns, so that a busy machine slows both. ``--before DIR`` times the same
commands from an older checkout (``DIR/avoidctl``) in the same turns; ``--loop`` adds the
live loop's 60 s run (bench/loop.py).
"""

from __future__ import annotations

import argparse
import compileall
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from baselines import COMPILED, REPLAY_STDLIB, SWEEP_NUMPY, TYPER_MIN, have_compiled
from loop import bench_loop, machine

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "friend_hand_stays.csv"
# the issue's figures (issue 19), measured before this work: the "old" column
ISSUE = {
    "replay_json_1m": "2.2-2.6x",
    "replay_json_10m": "8-9x",
    "replay_out_10m": "2.3-3.1x",
    "sweep_100x100": "4.4x",
    "tiny_replay": "1.8x",
}
SPEEDUP_TARGET = 1.8  # 2 workers against 1, on a 2-core machine (issue 30)
TARGETS = {
    "replay_json_1m": 1.0,
    "replay_json_10m": 2.0,
    "replay_out_10m": 1.5,
    "sweep_100x100": 1.5,
    "tiny_replay": 1.3,
    "help_startup": 1.3,
}


def write_log(path: Path, frames: int, seed: int = 1, times: bool = True) -> Path:
    """A session: the hand goes to a spot (28 % of spots inside 76 cm), lingers, goes on;
    the readings lag it with sensor noise, and 0.6 % of frames start a burst of 1-8 blank
    readings. Never a blank last line (it would be no reading at all)."""
    rng = np.random.default_rng(seed)
    lengths = rng.integers(30, 400, size=frames // 30 + 2)
    inside = rng.random(len(lengths)) < 0.28
    spots = np.where(inside, rng.uniform(5, 76, len(lengths)), rng.uniform(76, 400, len(lengths)))
    target = np.repeat(spots, lengths)[:frames].tolist()
    noise = rng.normal(0, 2.0, frames).tolist()
    d, x = [], 300.0
    for want, jitter in zip(target, noise, strict=True):
        x += 0.15 * (want - x) + jitter
        d.append(x)
    cells = np.char.mod("%.1f", np.clip(d, 2.0, 400.0)).astype(object)
    blank = np.zeros(frames + 8, dtype=bool)
    for start, size in zip(
        np.flatnonzero(rng.random(frames) < 0.006).tolist(),
        rng.integers(1, 9, frames).tolist(),
        strict=False,
    ):
        blank[start : start + size] = True
    blank[frames - 1] = False
    cells[blank[:frames]] = ""
    with path.open("w") as handle:
        if times:
            stamps = np.char.mod("%.1f", np.arange(1, frames + 1) / 10).astype(object)
            handle.write("time_s,distance_cm\n" + "\n".join(stamps + "," + cells) + "\n")
        else:
            handle.write("distance_cm\n" + "\n".join(cells) + "\n")
    return path


def settings() -> dict[str, Any]:
    """The default profile's numbers for a friend, as the baselines take them (they read
    no YAML: the plainest loop is handed its constants)."""
    from avoidctl.config.pipeline import Pipeline, load
    from avoidctl.step.model import PHASES
    from avoidctl.step.names import RelationshipName

    pipe = Pipeline.build(load("default"), RelationshipName.friend)
    p, av = pipe.params, pipe.animator.avoidance
    assert p.median_window == 1 and p.approach_gain == 0 and p.discharge == 1  # as the loop
    names = "a b decay personal_space_cm tolerance max_dislike idle_floor min_cm below_min_cm"
    names += " max_cm above_max_cm hold_frames missing_cm"
    return {
        **{name: getattr(p, name) for name in names.split()},
        "speed_min": av.speed_min,
        "speed_max": av.speed_max,
        "speed_gain": av.speed_gain,
        "speed_cap": av.speed_cap,
        "total_s": av.curve.end_s + av.return_s,
        "idle_fraction": pipe.setup.loaded.profile.idle_floor,
        "head": {
            "profile": "default",
            "relationship": pipe.relationship.value,
            "dominance": pipe.dominance.value,
        },
        "motion": p.avoidance_motion,
        "phases": [phase.value for phase in PHASES],  # idle, endurance, avoidance first
    }


def sweep_specs(side: int) -> list[str]:
    """The sweep's grid: ``side`` tolerances x ``side`` decays."""
    return [
        f"friend.tolerance=0.5:{0.5 + 0.01 * (side - 1):.2f}:0.01",
        f"decay=0.5:{0.5 + 0.004 * (side - 1):.3f}:0.004",
    ]


def run(command: list[str], cwd: Path | None = None) -> bytes:
    done = subprocess.run(command, check=True, capture_output=True, cwd=cwd)
    return done.stdout


def side_by_side(commands: dict[str, Callable[[], object]], runs: int) -> dict[str, float]:
    """The median seconds of each, the commands taking turns ``runs`` times."""
    times: dict[str, list[float]] = {name: [] for name in commands}
    for _ in range(runs):
        for name, command in commands.items():
            start = time.perf_counter()
            command()
            times[name].append(time.perf_counter() - start)
    return {name: statistics.median(values) for name, values in times.items()}


def avoidctl(*args: str, before: Path | None = None) -> Callable[[], bytes]:
    """``python -m avoidctl ARGS``, from ``before``'s checkout when given."""
    return lambda: run([sys.executable, "-m", "avoidctl", *args], cwd=before)


def python(script: str, *args: str) -> Callable[[], bytes]:
    return lambda: run([sys.executable, "-c", script, *args])


def same_output(ours: Callable[[], bytes], base: Callable[[], bytes], what: str) -> None:
    """Every figure the baseline prints is avoidctl's, exactly (floats as printed: repr);
    avoidctl may print more (figures of inputs the baselines do not have)."""
    mine, theirs = json.loads(ours()), json.loads(base())
    differ = [key for key, value in theirs.items() if mine.get(key) != value]
    if differ:
        raise SystemExit(f"{what}: the baseline's {', '.join(differ)} differ from avoidctl's")


def goal(
    name: str, commands: dict[str, Callable[[], object]], runs: int, size: str
) -> dict[str, Any]:
    """Times ``commands`` (avoidctl, baseline, and avoidctl from ``before`` if given)."""
    medians = side_by_side(commands, runs)
    row: dict[str, Any] = {
        "goal": name,
        "avoidctl_s": medians["avoidctl"],
        "baseline_s": medians["baseline"],
        "ratio": medians["avoidctl"] / medians["baseline"],
        "target": TARGETS.get(name),
        "issue": ISSUE.get(name, ""),
        "runs": runs,
        "size": size,
    }
    if "before" in medians:
        row["before_s"] = medians["before"]
        row["before_ratio"] = medians["before"] / medians["baseline"]
    return row


def whole_process(folder: Path, quick: bool, before: Path | None) -> list[dict[str, Any]]:
    """Whole process against whole process: what a user waits for."""
    config = json.dumps(settings())
    commands = {
        "avoidctl": avoidctl("--help"),
        "baseline": lambda: run([sys.executable, "-c", "import typer, rich"]),
    }
    if before is not None:
        commands["before"] = avoidctl("--help", before=before)
    rows = [goal("help_startup", commands, 5 if quick else 15, "--help")]
    frames = 100_000 if quick else 1_000_000
    log = str(write_log(folder / "replay.csv", frames))
    ours = avoidctl("replay", log, "-r", "friend", "--json")
    base = python(REPLAY_STDLIB, log, config)
    same_output(ours, base, "replay --json")
    commands = {"avoidctl": ours, "baseline": base}
    if before is not None:
        commands["before"] = avoidctl("replay", log, "-r", "friend", "--json", before=before)
    rows.append(goal("replay_json_1m", commands, 3 if quick else 5, f"{frames:,} frames"))

    hour = str(write_log(folder / "hour.csv", 36_000, seed=2))
    side = 30 if quick else 100
    grid = [arg for spec in sweep_specs(side) for arg in ("--param", spec)]
    out, base_out = folder / "sweep.csv", folder / "base_sweep.csv"
    ours = avoidctl("sweep", hour, "-r", "friend", *grid, "--out", str(out))
    base = python(SWEEP_NUMPY, hour, config, json.dumps(grid), str(base_out))
    ours(), base()
    if out.read_bytes() != base_out.read_bytes():
        raise SystemExit("sweep: the baseline does not write what avoidctl writes")
    commands = {"avoidctl": ours, "baseline": base}
    if before is not None:
        commands["before"] = avoidctl(
            "sweep", hour, "-r", "friend", *grid, "--out", str(folder / "b.csv"), before=before
        )
    rows.append(goal("sweep_100x100", commands, 3, f"{side} x {side}, 36,000 frames"))

    ours = avoidctl("replay", str(EXAMPLE), "-r", "friend", "--json")
    commands = {"avoidctl": ours, "baseline": python(TYPER_MIN, str(EXAMPLE))}
    if before is not None:
        commands["before"] = avoidctl(
            "replay", str(EXAMPLE), "-r", "friend", "--json", before=before
        )
    rows.append(goal("tiny_replay", commands, 5 if quick else 15, "90 frames"))
    return rows


def compiled(folder: Path, quick: bool, before: Path | None) -> list[dict[str, Any]]:
    """10M frames against a compiled loop (numba), and pyarrow's writer for --out."""
    frames = 1_000_000 if quick else 10_000_000
    log = str(write_log(folder / "big.csv", frames, seed=3))
    config = json.dumps(settings())
    script = folder / "compiled.py"  # a file, so that numba caches what it compiled
    script.write_text(COMPILED)
    loop = [sys.executable, str(script), log, config]
    ours = avoidctl("replay", log, "-r", "friend", "--json")
    same_output(ours, lambda: run(loop), "replay --json (compiled)")  # and compiles it
    rows = []
    commands = {"avoidctl": ours, "baseline": lambda: run(loop)}
    if before is not None:
        commands["before"] = avoidctl("replay", log, "-r", "friend", "--json", before=before)
    rows.append(goal("replay_json_10m", commands, 3, f"{frames:,} frames"))
    out = str(folder / "frames.csv")
    commands = {
        "avoidctl": avoidctl("replay", log, "-r", "friend", "--out", out),
        "baseline": lambda: run([*loop, str(folder / "base_frames.csv")]),
    }
    if before is not None:
        commands["before"] = avoidctl("replay", log, "-r", "friend", "--out", out, before=before)
    rows.append(goal("replay_out_10m", commands, 3, f"{frames:,} frames"))
    return rows


def in_process(folder: Path, quick: bool) -> list[dict[str, Any]]:
    """The work alone, in this process: no start-up on either side."""
    from avoidctl.analysis.replay.stepping import replay
    from avoidctl.analysis.sweep.grid import build_grid, parse_param
    from avoidctl.analysis.sweep.simulate import run_sweep
    from avoidctl.config.pipeline import Pipeline, load
    from avoidctl.records.distance_log import read_distance_log
    from avoidctl.step.names import RelationshipName

    config = json.dumps(settings())
    log = folder / ("replay.csv")
    setup = load("default")
    pipe = Pipeline.build(setup, RelationshipName.friend)
    stdlib: dict[str, Any] = {}
    exec(REPLAY_STDLIB.replace("\nmain()", ""), stdlib)  # its function, not its run
    commands = {
        "avoidctl": lambda: replay(pipe, read_distance_log(log)),
        "baseline": lambda: stdlib["summary"](str(log), config),
    }
    rows = [goal("replay_in_process", commands, 3, "as replay_json_1m")]
    side = 30 if quick else 100
    specs = sweep_specs(side)
    hour = folder / "hour.csv"
    numpy_loop: dict[str, Any] = {}
    exec(SWEEP_NUMPY.replace("\nmain()", ""), numpy_loop)
    grid_args = json.dumps([x for s in specs for x in ("--param", s)])

    def sweep() -> None:
        grid = build_grid(setup, [parse_param(s) for s in specs], RelationshipName.friend, None)
        list(run_sweep(grid, [read_distance_log(hour)]))

    commands = {
        "avoidctl": sweep,
        "baseline": lambda: numpy_loop["rows"](str(hour), config, grid_args),
    }
    rows.append(goal("sweep_in_process", commands, 3, "as sweep_100x100"))
    return rows


def on_workers(folder: Path, quick: bool) -> list[dict[str, Any]]:
    """The sweep's and the fit's speed-up on 2 workers against 1, and on a LocalCluster of
    two worker processes, each the same command taking turns; the machine's load beside."""
    import contextlib

    hour = folder / "hour.csv"
    if not hour.exists():
        write_log(hour, 36_000, seed=2)
    side = 30 if quick else 100
    grid = [arg for spec in sweep_specs(side) for arg in ("--param", spec)]
    sys.path.insert(0, str(ROOT / "tests"))
    from test_fit import make_trials, write_table

    trials = make_trials(folder, 40, ["friend.tolerance=1.1", "friend.decay=0.75"], seed=7)
    write_table(folder / "trials.csv", trials)
    fit = ["fit", str(folder / "trials.csv"), "-r", "friend", "--params", "tolerance,decay"]
    cases = {
        "sweep_workers": (
            ["sweep", str(hour), "-r", "friend", *grid],
            f"{side} x {side}, 36,000 frames",
        ),
        "fit_workers": ([*fit, "--json"], "40 trials, 2 keys"),
    }
    with contextlib.ExitStack() as stack:
        ways = {"1 worker": ["--workers", "1"], "2 workers": ["--workers", "2"]}
        try:
            import distributed

            local = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
                )
            )
            ways["cluster"] = ["--scheduler", local.scheduler_address]
        except ImportError:
            print("dask.distributed is not installed: no LocalCluster run", file=sys.stderr)
        rows = []
        for name, (args, size) in cases.items():
            commands = {way: avoidctl(*args, *more) for way, more in ways.items()}
            outputs = {way: command() for way, command in commands.items()}
            if len(set(outputs.values())) != 1:
                raise SystemExit(f"{name}: the output differs between {', '.join(ways)}")
            load = os.getloadavg()
            medians = side_by_side({**commands, **CPU_LOOPS}, 3)
            row: dict[str, Any] = {
                "goal": name,
                "size": size,
                "load": load,
                "load_after": os.getloadavg(),
                **{f"{way}_s": seconds for way, seconds in medians.items()},
                "speedup_2": medians["1 worker"] / medians["2 workers"],
                "machine_2": medians["loop, 1 process"] / medians["loop, 2 processes"],
                "target": SPEEDUP_TARGET if name == "sweep_workers" else None,
            }
            if "cluster" in medians:
                row["speedup_cluster"] = medians["1 worker"] / medians["cluster"]
            rows.append(row)
    return rows


def _cpu_loops(work: int) -> dict[str, Callable[[], object]]:
    """A plain Python loop of ``work`` steps in one process, and cut in two halves run at
    once by two: what this machine gives two processes, in the same turns as the
    commands (a shared machine's second core can be another's)."""
    loop = "import sys\ndef f(n):\n    x = 0\n    for i in range(n): x += i * i\n"
    loop += "f(int(sys.argv[1]))"

    def at_once(parts: int) -> None:
        share = [sys.executable, "-c", loop, str(work // parts)]
        for proc in [subprocess.Popen(share) for _ in range(parts)]:
            proc.wait()

    return {"loop, 1 process": lambda: at_once(1), "loop, 2 processes": lambda: at_once(2)}


CPU_LOOPS = _cpu_loops(16_000_000)  # about 2 s on one core here


def print_workers(rows: list[dict[str, Any]]) -> None:
    print(f"{'on workers':20s} {'1 worker':>9s} {'2 workers':>9s} {'speed-up':>8s} {'target':>7s} "
          f"{'cluster':>9s} {'speed-up':>8s} {'machine':>7s}  load (1 min) before -> after  "
          "size")  # fmt: skip
    for row in rows:
        target = f">={row['target']:g}" if row["target"] else ""
        cluster = (
            f"{row['cluster_s']:8.3f}s {row['speedup_cluster']:8.2f}"
            if "cluster_s" in row
            else f"{'':9s} {'':8s}"
        )
        print(
            f"{row['goal']:20s} {row['1 worker_s']:8.3f}s {row['2 workers_s']:8.3f}s "
            f"{row['speedup_2']:8.2f} {target:>7s} {cluster} {row['machine_2']:7.2f}  "
            f"{row['load'][0]:.1f} -> {row['load_after'][0]:.1f}  {row['size']}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="reduced sizes, about a minute")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--before", type=Path, help="a checkout of older code to time too")
    parser.add_argument("--big", action="store_true", help="the 10M-frame goals (numba, pyarrow)")
    parser.add_argument("--loop", action="store_true", help="the live loop's 60 s run too")
    parser.add_argument("--workers-only", action="store_true", help="only the speed-ups on workers")
    args = parser.parse_args()
    # bytecode for avoidctl (the one imported here, a checkout's or another on the path),
    # as an installed wheel has it: with PYTHONDONTWRITEBYTECODE each start compiles it
    import avoidctl

    compileall.compile_dir(str(Path(avoidctl.__file__).parent), quiet=1)
    if args.before is not None:
        compileall.compile_dir(str(args.before / "avoidctl"), quiet=1)
    results: dict[str, Any] = {"machine": machine(), "load": os.getloadavg(), "quick": args.quick}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        rows = [] if args.workers_only else whole_process(folder, args.quick, args.before)
        rows += [] if args.workers_only else in_process(folder, args.quick)
        if args.big and have_compiled():
            rows += compiled(folder, args.quick, args.before)
        elif args.big:
            print("--big: numba and pyarrow are not installed; left out", file=sys.stderr)
        results["workers"] = on_workers(folder, args.quick)
    results["goals"] = rows
    results["load_after"] = os.getloadavg()
    if args.loop:
        results["loop"] = bench_loop(5.0 if args.quick else 60.0)
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(
        f"machine: {results['machine']}, load {results['load'][0]:.1f} -> "
        f"{results['load_after'][0]:.1f}{'  (quick)' if args.quick else ''}"
    )
    print(
        f"{'goal':20s} {'avoidctl':>9s} {'baseline':>9s} {'ratio':>6s} {'target':>7s} "
        f"{'before':>7s} {'issue':>9s}  size"
    )
    for row in rows:
        target = f"<={row['target']:g}" if row["target"] else ""
        before = f"{row['before_ratio']:.2f}" if "before_ratio" in row else ""
        print(
            f"{row['goal']:20s} {row['avoidctl_s']:8.3f}s {row['baseline_s']:8.3f}s "
            f"{row['ratio']:6.2f} {target:>7s} {before:>7s} {row['issue']:>9s}  {row['size']}"
        )
    print_workers(results["workers"])
    for key, value in results.get("loop", {}).items():
        print(f"  loop {key:25s} {value}")


if __name__ == "__main__":
    main()
