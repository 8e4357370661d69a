"""A long log read one process ahead gives the blocks, the errors and the end that
reading it inline gives, and its reader never outlives the replay."""

from __future__ import annotations

import multiprocessing
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from avoidctl.errors import InputError
from avoidctl.records import read_ahead as ahead
from avoidctl.records.distance_log import Block, read_distance_log
from avoidctl.records.sensor_log import fused
from avoidctl.step.fusion import Fusion


def session(path: Path, rows: int, bad_line: int | None = None) -> Path:
    """time_s, distance_cm (blanks and none now and then) and audience; with
    ``bad_line``, that line's reading is no number."""
    rng = random.Random(7)
    lines, d = ["time_s,distance_cm,audience"], 200.0
    for i in range(1, rows + 1):
        d = min(max(d + rng.gauss(0, 6), 2.0), 400.0)
        cell = "" if rng.random() < 0.02 else "none" if rng.random() < 0.01 else f"{d:.1f}"
        lines.append(f"{i / 10:.1f},{cell},{rng.randrange(4)}")
    if bad_line is not None:
        lines[bad_line - 1] = lines[bad_line - 1].split(",")[0] + ",12 cm,0"
    path.write_text("\n".join(lines) + "\n")
    return path


def same_blocks(a: list[Block], b: list[Block]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.readings, y.readings)  # NaN where NaN
        np.testing.assert_array_equal(x.times_s, y.times_s)
        np.testing.assert_array_equal(x.audience, y.audience)


@pytest.fixture
def every_log_ahead(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every log counts as long: the reader process is used whatever its size."""
    monkeypatch.setattr(ahead, "READ_AHEAD_BYTES", 0)


@pytest.mark.usefixtures("every_log_ahead")
def test_the_blocks_read_ahead_are_the_blocks_read_inline(tmp_path: Path) -> None:
    log = read_distance_log(session(tmp_path / "log.csv", 5_000))
    inline = list(log.blocks(700))
    assert len(inline) == 8
    same_blocks(list(ahead.read_ahead(log, 700)), inline)
    assert multiprocessing.active_children() == []


@pytest.mark.usefixtures("every_log_ahead")
def test_several_sensors_read_ahead_keep_each_sensors_readings(tmp_path: Path) -> None:
    rng = random.Random(3)
    rows = ["distance_raw_cm,distance_raw_cm_1,distance_raw_cm_2"]
    for _ in range(3_000):
        a, b = (rng.choice(["", f"{rng.uniform(5, 300):.1f}"]) for _ in range(2))
        rows.append(f",{a},{b}")
    path = tmp_path / "two.csv"
    path.write_text("\n".join(rows) + "\n")
    log = fused(read_distance_log(path), Fusion("nearest", (1.0, 1.0), (0.0, -2.0)))
    inline = list(log.blocks(400))
    got = list(ahead.read_ahead(log, 400))
    same_blocks(got, inline)
    for x, y in zip(got, inline, strict=True):
        np.testing.assert_array_equal(x.each, y.each)
    assert np.isnan(inline[0].readings).any() and not np.isnan(inline[0].readings).all()


@pytest.mark.usefixtures("every_log_ahead")
def test_a_bad_line_far_down_is_named_as_inline(tmp_path: Path) -> None:
    """The problem is raised after the blocks before it, naming its file, line and field."""
    log = read_distance_log(session(tmp_path / "log.csv", 5_000, bad_line=4_321))
    got: list[Block] = []
    with pytest.raises(InputError) as caught:
        got.extend(ahead.read_ahead(log, 700))
    problem = caught.value.problems[0]
    assert (problem.source, problem.line, problem.field) == (str(log.path), 4_321, "distance_cm")
    assert len(got) == 6  # the blocks before the one holding line 4,321
    assert multiprocessing.active_children() == []


@pytest.mark.usefixtures("every_log_ahead")
def test_a_replay_that_stops_early_stops_its_reader(tmp_path: Path) -> None:
    log = read_distance_log(session(tmp_path / "log.csv", 20_000))
    blocks = ahead.read_ahead(log, 500)
    next(blocks)
    assert len(multiprocessing.active_children()) == 1
    blocks.close()
    assert multiprocessing.active_children() == []


def test_a_short_log_is_read_inline(tmp_path: Path) -> None:
    log = read_distance_log(session(tmp_path / "log.csv", 2_000))
    assert log.path.stat().st_size < ahead.READ_AHEAD_BYTES
    blocks = ahead.read_ahead(log, 500)
    next(blocks)
    assert multiprocessing.active_children() == []
    blocks.close()


def children_of(pid: int) -> list[int]:
    """The processes whose parent is ``pid``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def running(pid: int) -> bool:
    """Not gone, and not a zombie left for a parent that no longer waits."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def start_replay(log: Path, *args: str) -> tuple[subprocess.Popen[str], int]:
    """The replay as its own process, and its helper's pid once it has one."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "avoidctl", "replay", str(log), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 30
    while not (children := children_of(proc.pid)) and time.monotonic() < deadline:
        assert proc.poll() is None, "the replay ended before its helper was seen"
        time.sleep(0.005)
    assert len(children) == 1, children
    return proc, children[0]


def reading(pid: int, log: Path) -> bool:
    """The process has ``log`` open."""
    try:
        links = [os.readlink(fd) for fd in Path(f"/proc/{pid}/fd").iterdir()]
    except OSError:
        return False
    return str(log) in links


def wait_gone(pid: int) -> bool:
    deadline = time.monotonic() + 10
    while running(pid) and time.monotonic() < deadline:
        time.sleep(0.02)
    gone = not running(pid)
    if not gone:
        os.kill(pid, signal.SIGKILL)
    return gone


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the process table from /proc")
@pytest.mark.parametrize("out", [False, True])
@pytest.mark.parametrize("when", ["at once", "mid-run"])
def test_no_helper_outlives_a_replay_killed_outright(out: bool, when: str, tmp_path: Path) -> None:
    """The replay killed (no handler runs), as its helper starts or once blocks flow
    (then likely in the middle of one): the helper, the reader (--json) or the frame log
    writer (--out), sees its parent gone and ends instead of waiting forever; the writer
    removes its partial file."""
    log = session(tmp_path / "long.csv", 400_000)
    assert log.stat().st_size > ahead.READ_AHEAD_BYTES
    frames = tmp_path / "frames.csv"
    proc, helper = start_replay(log, *(["--out", str(frames)] if out else ["--json"]))
    if when == "mid-run":
        partial = tmp_path / "frames.csv.partial"
        deadline = time.monotonic() + 20
        while out and not (partial.exists() and partial.stat().st_size > 1 << 20):
            assert time.monotonic() < deadline
            time.sleep(0.005)
        time.sleep(0.05)
    else:
        os.kill(proc.pid, signal.SIGSTOP)  # the replay takes no more blocks, sends none
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert wait_gone(helper)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.csv"]


@pytest.mark.skipif(sys.platform != "linux", reason="the kernel's parent-death signal")
def test_a_reader_that_is_not_waiting_ends_with_the_replay(tmp_path: Path) -> None:
    """A reader busy elsewhere than the pipe (here: stopped; in life, rescanning a long
    log row by row to name an error's line) cannot see its replay gone: the kernel ends
    it when the replay dies."""
    log = session(tmp_path / "long.csv", 400_000)
    proc, reader = start_replay(log, "--json")
    deadline = time.monotonic() + 20
    while not reading(reader, log) and time.monotonic() < deadline:  # set up to die first
        time.sleep(0.002)
    os.kill(reader, signal.SIGSTOP)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert wait_gone(reader)


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the process table from /proc")
def test_a_reader_killed_mid_block_ends_the_replay_with_a_message(tmp_path: Path) -> None:
    """The reader killed while it sends a block (the replay stopped meanwhile, so that the
    pipe is full): the replay, let go on, ends with a message (exit 2), not waiting for
    the rest of the block forever."""
    log = session(tmp_path / "long.csv", 400_000)
    proc, reader = start_replay(log, "--json")
    os.kill(proc.pid, signal.SIGSTOP)
    time.sleep(0.3)  # the reader fills the pipe, and waits in the middle of a block
    os.kill(reader, signal.SIGKILL)
    os.kill(proc.pid, signal.SIGCONT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2, err
    assert f"avoidctl: error: {log}: the log reader stopped before the end" in err
    assert "Traceback" not in err
