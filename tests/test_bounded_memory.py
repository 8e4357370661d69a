"""Memory that does not grow with the input: a log's length does not change what replay
holds. Each command runs as its own process under a fresh parent, whose children's peak
resident memory (getrusage) is that command's alone."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

PEAK_OF = """
import resource, subprocess, sys
done = subprocess.run(sys.argv[1:], capture_output=True, text=True)
sys.stderr.write(done.stderr)
print(done.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def peak_mb(*args: str) -> float:
    """The peak resident memory of ``avoidctl ARGS`` (in MB), which must succeed."""
    env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(REPO / ".no-config")}
    done = subprocess.run(
        [sys.executable, "-c", PEAK_OF, sys.executable, "-m", "avoidctl", *args],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    status, kilobytes = done.stdout.split()
    assert status == "0", done.stderr
    return int(kilobytes) / 1024


def wandering_log(path: Path, rows: int) -> Path:
    """A person wandering 2-400 cm with blank readings (dropouts) every so often."""
    lines = (
        f"{i / 10:.1f},{'' if i % 37 == 0 else f'{2 + (i * 7919) % 3980 / 10:.1f}'}"
        for i in range(1, rows + 1)
    )
    path.write_text("time_s,distance_cm\n" + "\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("sink", ["--out", "--json"])
def test_replay_memory_does_not_grow_with_the_log(tmp_path: Path, sink: str) -> None:
    """Six times the rows, the same memory within a little: before the log streamed,
    each million rows more held ~280 MB more (~70 MB for the quarter million here)."""
    short = wandering_log(tmp_path / "short.csv", 50_000)
    long = wandering_log(tmp_path / "long.csv", 300_000)
    peaks = []
    for log in (short, long):
        args = ["replay", str(log), "-r", "friend"]
        args += ["--out", str(log.with_suffix(".frames.csv"))] if sink == "--out" else ["--json"]
        peaks.append(peak_mb(*args))
    assert peaks[1] - peaks[0] < 40, peaks


def test_sweep_memory_grows_by_bytes_not_profiles_per_combination(tmp_path: Path) -> None:
    """Six times the combinations (5,000 and 30,000): a few MB more, their numbers, as
    the rows are written as they come; when each was kept as a profile, 50,000 more held
    ~1 GB more (~500 MB for the 25,000 here)."""
    log = str(wandering_log(tmp_path / "log.csv", 3000))
    peaks = []
    for last in ("0.549", "0.799"):  # friend.tolerance: 50 values, then 300
        out = tmp_path / f"sweep{last}.csv"
        peaks.append(
            peak_mb(
                "sweep", log, "-r", "friend", "--out", str(out),
                "--param", "decay=0.5:0.599:0.001",
                "--param", f"friend.tolerance=0.5:{last}:0.001",
            )
        )  # fmt: skip
        assert out.read_text().count("\n") == 1 + 100 * round((float(last) - 0.499) * 1000)
    assert peaks[1] - peaks[0] < 40, peaks


def test_sweep_of_the_curve_of_n_keeps_to_its_memory_budget(tmp_path: Path) -> None:
    """friend.a x friend.b: each combination its own curve of n, each built as a profile.
    Over 65,536 distinct distances (a column of n is 512 KB) the chunks' tables of n fill
    the budget; the peak above a sweep of one combination of the same log stays within
    it. Before, a chunk's table was still held while the next one's was made, and each
    value's pipeline (some 20 KB) was kept: 101 MB above it with --memory-budget 64."""
    log = tmp_path / "far.csv"  # beyond the friend's personal space, each distance once
    rows = (f"{i / 10:.1f},{100 + i * 0.005:.3f}" for i in range(1 << 16))
    log.write_text("time_s,distance_cm\n" + "\n".join(rows) + "\n")
    sweep = ["sweep", str(log), "-r", "friend", "--workers", "1"]
    one = peak_mb(*sweep, "--out", str(tmp_path / "one.csv"), "--param", "decay=0.5")
    out = tmp_path / "curves.csv"
    peak = peak_mb(
        *sweep, "--out", str(out), "--memory-budget", "64",
        "--param", "friend.a=0.5:0.599:0.001", "--param", "friend.b=-0.05,-0.04",
    )  # fmt: skip
    assert out.read_text().count("\n") == 1 + 100 * 2
    assert 32 < peak - one <= 64, (one, peak)  # the budget used, and kept to


def test_a_sweep_whose_every_combination_senses_differently_holds_what_it_charges(
    tmp_path: Path,
) -> None:
    """missing_reading.then_cm x hold_s: each combination its own distances (a group of
    its own). The peak resident memory grows with the combinations by no more than the
    budget charges each (``held_bytes``): 6,000 more, 2.2 MB. Before, building the grid
    held a Params and a dictionary entry for every group: some 2 KB each, 12 MB here."""
    from avoidctl.analysis.sweep.budget import held_bytes
    from avoidctl.analysis.sweep.grid import Grid

    log = tmp_path / "near_then_gone.csv"  # a hand held near, then the readings stop
    log.write_text("distance_cm\n" + "35\n" * 15 + "\n" * 30 + "35\n")
    peaks = []
    for last in ("0.9", "6.9"):  # 10 and 70 values of hold_s
        out = tmp_path / f"hold-to-{last}.csv"
        sweep = ["sweep", str(log), "-r", "friend", "--workers", "1", "--out", str(out)]
        sweep += ["--param", "missing_reading.then_cm=100:199:1"]
        peaks.append(peak_mb(*sweep, "--param", f"missing_reading.hold_s=0:{last}:0.1"))
        shares = {row.split(",")[-1] for row in out.read_text().splitlines()[1:]}
        assert len(shares) > 1, "the settings change what the sweep finds"
    grown = (peaks[1] - peaks[0]) * 2**20
    allowed = held_bytes(6000, Grid.BYTES_PER_COMBINATION, 1)
    assert grown <= allowed, f"{grown / 6000:.0f} bytes a combination, {allowed / 6000:.0f} charged"
