"""A run's log is evidence: one log per run, created before anything else, complete or
clearly not, whatever stops the run (a second run on the same log, a full disk, a closed
output). Real processes, real signals, a real full file system. (SIGHUP and SIGQUIT:
test_run.py, with the other signals.)"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from cli_server import Forked

from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.records.frame_log import FRAME_COLUMNS
from conftest import DEFAULT_PROFILE, run_cli
from harness import assert_arm_safe, finish, hand_at, rows, start, start_run, wait_rows


def sim_run(cwd: Path, *args: str) -> subprocess.Popen[str] | Forked:
    return start(["run", "--sim", "--no-live", *args], cwd)


def test_two_runs_given_one_log_at_once_never_share_it(tmp_path: Path) -> None:
    """Started in the same instant with the same --log: one takes the log, the other
    stops at once (exit 2) before its briefing; the log is one run's, whole."""
    log = tmp_path / "run.csv"
    procs = [sim_run(tmp_path, "--duration", "2", "--log", str(log)) for _ in range(2)]
    results = [finish(p) for p in procs]
    codes = sorted(code for code, _, _ in results)
    assert codes == [0, 2], results
    loser = next(r for r in results if r[0] == 2)
    assert "already exists" in loser[2] and "Personality" not in loser[1]
    frames = rows(log)
    assert [int(r["frame"]) for r in frames] == list(range(1, len(frames) + 1))
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 0 and side["frames"] == len(frames)


def test_default_log_names_never_collide(tmp_path: Path) -> None:
    """Two runs in the same second without --log: two logs, two sidecars."""
    procs = [sim_run(tmp_path, "--duration", "1") for _ in range(2)]
    results = [finish(p) for p in procs]
    assert [code for code, _, _ in results] == [0, 0], results
    logs = sorted((tmp_path / "runs").glob("*.csv"))
    assert len(logs) == 2
    for log in logs:
        side = json.loads(log.with_suffix(".run.json").read_text())
        assert side["log"] == str(Path("runs") / log.name) and side["frames"] == len(rows(log))


def test_a_closed_output_before_the_first_frame_leaves_no_stub(tmp_path: Path) -> None:
    """`avoidctl run ... | true`: the briefing cannot be printed, the run stops, and no
    header-only log is left to block the next run on that --log."""
    log = tmp_path / "run.csv"
    proc = sim_run(tmp_path, "--duration", "1", "--log", str(log))
    assert proc.stdout is not None
    proc.stdout.close()
    code, _, err = proc.wait(timeout=30), None, proc.stderr.read() if proc.stderr else ""
    assert code != 0 and "Traceback" not in err
    assert not log.exists() and not log.with_suffix(".run.json").exists()
    again = sim_run(tmp_path, "--duration", "1", "--log", str(log))
    assert finish(again)[0] == 0
    assert len(rows(log)) >= 5


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 2 MiB tmpfs: a file system that really fills up."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(disk)], capture_output=True
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


def fill(disk: Path, leave: int = 0) -> None:
    """The disk full, but for ``leave`` bytes."""
    fd = os.open(disk / "filler", os.O_WRONLY | os.O_CREAT)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError:
        pass
    finally:
        if leave:
            os.ftruncate(fd, max(0, os.fstat(fd).st_size - leave))
        os.close(fd)


def test_a_full_disk_mid_run_stops_at_neutral_with_whole_rows(
    small_disk: Path, arm: VirtualMyCobot
) -> None:
    """The disk fills up mid-run: the arm goes to neutral, the run exits 5 (not 2, not
    the user's fault), the log ends on a whole row, and the sidecar says why and how many
    frames the log holds; the log still replays."""
    log = small_disk / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log)
        wait_rows(log, 20)
        fill(small_disk)
        code, _out, err = finish(proc)
    assert code == 5, err
    assert "No space left" in err and "Traceback" not in err
    assert_arm_safe(arm)
    text = log.read_text()
    assert text.endswith("\n")
    with log.open(newline="") as handle:
        table = list(csv.reader(handle))
    assert all(len(row) == len(FRAME_COLUMNS) for row in table)
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 5 and "No space left" in side["end_reason"]
    assert side["frames"] == len(table) - 1 >= 20
    (small_disk / "filler").unlink()
    replayed = run_cli("replay", str(log), "--json")
    assert replayed.returncode == 0, replayed.stderr
    assert json.loads(replayed.stdout)["frames"] == side["frames"]


def test_a_full_disk_at_a_reload_still_records_how_the_run_ended(
    small_disk: Path, arm: VirtualMyCobot
) -> None:
    """12 KiB left when the profile is edited: the reload's record (the profile and six
    motions, some 20 KB) does not fit. The run stops at neutral (exit 5) with its end
    in the sidecar (why, exit status, frames, timing), the reload named as not recorded,
    and the log replays."""
    profile = small_disk.parent / "mine.yaml"
    text = DEFAULT_PROFILE.read_text()
    profile.write_text(text)
    log = small_disk / "run.csv"
    with VirtualArduino(hand_at(300.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log, "--profile", str(profile))
        wait_rows(log, 20)
        fill(small_disk, leave=12 * 1024)
        profile.write_text(text.replace("    tolerance: 0.75 ", "    tolerance: 2.9  ", 1))
        code, _out, err = finish(proc)
    assert code == 5, err
    assert "No space left" in err and "Traceback" not in err
    assert_arm_safe(arm)
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 5 and "No space left" in side["end_reason"]
    assert side["frames"] == len(rows(log)) >= 20 and side["timing"]["achieved_hz"] > 0
    assert side["not_recorded"] == {"reloads": "No space left on device"}
    assert "reloads" not in side  # the first reload: none is on disk
    (small_disk / "filler").unlink()
    replayed = run_cli("replay", str(log), "--json")
    assert replayed.returncode == 0, replayed.stderr
    assert json.loads(replayed.stdout)["frames"] == side["frames"]


@pytest.mark.parametrize("rows_in_log", [90, 200_000])
def test_replay_into_a_closed_pipe_stops_quietly(tmp_path: Path, rows_in_log: int) -> None:
    """`avoidctl replay LOG --out /dev/stdout | head -1`: the reader goes away; replay
    stops without a word (no error, no traceback, no summary), exit 1, as other tools in
    a pipe do, whether the frames are written here or, for a long log, by the background
    writer (whose closed pipe was lost: only the summary, then on standard output, met
    it). A short log may be written whole before the reader goes: then it ends as
    usual, its summary on standard error."""
    log = tmp_path / "log.csv"
    log.write_text("distance_cm\n" + "30.5\n" * rows_in_log, encoding="utf-8")
    proc = subprocess.Popen(
        [sys.executable, "-m", "avoidctl", "replay", str(log), "--out", "/dev/stdout"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    assert proc.stdout is not None and proc.stderr is not None
    assert proc.stdout.readline().startswith(b"frame,time_s,")
    proc.stdout.close()
    err = proc.stderr.read().decode()
    code = proc.wait(timeout=60)
    if rows_in_log > 1000 or code != 0:
        assert (code, err) == (1, "")
    else:
        assert "frames written to /dev/stdout" in err and "rror" not in err


def test_under_nohup_a_hang_up_is_ignored(tmp_path: Path, arm: VirtualMyCobot) -> None:
    """`nohup avoidctl run ...`: SIGHUP was set to be ignored, and stays so; the run goes
    on until it is stopped otherwise."""
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(300.0)) as sensor:
        env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(tmp_path / "config")}
        command = [sys.executable, "-m", "avoidctl", "run", "--sensor", sensor.path]
        command += ["--arm", arm.path, "--no-live", "--log", str(log)]
        proc = subprocess.Popen(
            command,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_IGN),
        )
        wait_rows(log, 10)
        proc.send_signal(signal.SIGHUP)
        wait_rows(log, len(rows(log)) + 10)  # still running
        proc.send_signal(signal.SIGINT)
        code, _out, err = finish(proc)
    assert code == 130, err
    assert json.loads(log.with_suffix(".run.json").read_text())["end_reason"] == "SIGINT"


def test_sim_applies_a_calibration_given_to_it(tmp_path: Path) -> None:
    calibration = tmp_path / "cal.json"
    calibration.write_text('{"scale": 1.1, "offset_cm": -3.0}', encoding="utf-8")
    log = tmp_path / "run.csv"
    result = run_cli(
        "run", "--sim", "--duration", "1", "--no-live", "--log", str(log),
        "--calibration", str(calibration), cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert str(calibration) in result.stdout  # named in the briefing
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["calibration"]["scale"] == 1.1 and side["calibration"]["offset_cm"] == -3.0
    missing = run_cli(
        "run", "--sim", "--duration", "1", "--log", str(tmp_path / "b.csv"),
        "--calibration", str(tmp_path / "nope.json"), cwd=tmp_path,
    )  # fmt: skip
    assert missing.returncode == 2 and "nope.json" in missing.stderr
