"""The experimenter at a real terminal (a pty that is the process's controlling terminal):
Enter to go on, keys during the trial (a mark, a typed note, the audience, the end key),
the questionnaire typed in; the terminal is as it was afterwards. And stdin that is no
terminal reads no keys."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import termios
import time
from pathlib import Path

from test_study_run import make_study

from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.live.keys import KeyReader
from conftest import run_cli
from harness import NEUTRAL, assert_arm_safe, rows, wait_rows

STUDY = """\
title: keys
profile: default
conditions:
  - {name: friend-high, relationship: friend, dominance: high}
trial: {duration_s: 30}
counterbalance: fixed
"""
# a session leader that opens a terminal makes it its controlling terminal, as a login does
ON_TERMINAL = """
import os, runpy, sys
os.dup2(os.open(sys.argv[1], os.O_RDWR), 0)
sys.argv = ["avoidctl", *sys.argv[2:]]
runpy.run_module("avoidctl", run_name="__main__")
"""


def wait_for(check: object, timeout_s: float = 20) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if callable(check) and check():
            return
        time.sleep(0.05)
    raise AssertionError("timed out")


def ended(sidecar: Path) -> bool:
    try:
        return "end_reason" in json.loads(sidecar.read_text())
    except ValueError:
        return False


def test_keys_at_a_terminal(tmp_path: Path) -> None:
    study = make_study(tmp_path, STUDY)
    master, slave = os.openpty()
    before = termios.tcgetattr(slave)
    log = study / "data" / "P01" / "01-friend-high.csv"
    command = [sys.executable, "-c", ON_TERMINAL, os.ttyname(slave), "study", "run", str(study)]
    with VirtualArduino([400.0]) as sensor, VirtualMyCobot(angles=NEUTRAL) as arm:
        command += ["-P", "P01", "--sensor", sensor.path, "--arm", arm.path, "--no-live"]
        proc = subprocess.Popen(
            command,
            cwd=tmp_path,
            env={**os.environ, "AVOIDCTL_CONFIG_DIR": str(tmp_path / "config")},
            start_new_session=True,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            os.write(master, b"\ny\n\n")  # briefed, consent confirmed, start the trial
            wait_rows(log, 3)
            assert not termios.tcgetattr(slave)[3] & termios.ECHO  # cbreak: keys unechoed
            os.write(master, b" ")
            os.write(master, b"nhello\x7fo there\r")  # a note, with a backspace
            os.write(master, b"3")
            n = len(rows(log))
            wait_rows(log, n + 3)
            os.write(master, b"e")
            wait_for(lambda: ended(log.with_suffix(".run.json")))
            assert termios.tcgetattr(slave) == before  # echo and line editing back
            os.write(master, b"9\n4\nit jumped\nbye\n")  # 9 is refused: asked again
            out, err = proc.communicate(timeout=30)
        finally:
            proc.kill()
            os.close(master)
        assert proc.returncode == 0, err
        assert_arm_safe(arm)
    os.close(slave)
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["end_reason"] == "the experimenter's key"
    [mark] = side["marks"]
    assert mark["frame"] >= 3 and mark["time_s"] > 0.2
    [note] = side["notes"]
    assert note["text"] == "hello there" and note["frame"] >= mark["frame"]
    [change] = side["audience_changes"]
    assert change["audience"] == 3 and change["frame"] >= note["frame"]
    watching = [int(r["audience"]) for r in rows(log)]  # the step sees it from the next frame
    assert watching.index(3) == change["frame"] and set(watching[change["frame"] :]) == {3}
    assert side["study"]["complete"] is True
    assert side["study"]["answers"] == {"alive": 4, "said": "it jumped"}
    assert "audience: 3" in out and "mark 1 at" in out
    assert "expected a whole number from 1 to 5" in out
    assert json.loads((log.parent / "end.json").read_text())["answers"] == {"comments": "bye"}
    consent = json.loads((log.parent / "consent.json").read_text())
    assert consent["confirmed_by"] == "the experimenter"
    # the export's events table: each key's event at its frame and time, the end's code
    events = tmp_path / "events.csv"
    out = ("--out", str(tmp_path / "trials.csv"), "--events", str(events))
    done = run_cli("study", "export", str(study), *out)
    assert done.returncode == 0, done.stderr
    with events.open(newline="") as handle:
        table = [(e["kind"], e["frame"], e["time_s"], e["value"]) for e in csv.DictReader(handle)]
    keyed = [(kind, f"{e['frame']}", repr(e["time_s"])) for kind, e in (
        ("mark", mark), ("note", note), ("audience_change", change)
    )]  # fmt: skip
    assert [row[:3] for row in table if row[0] != "trial_end"] == keyed
    assert [row[3] for row in table] == ["1", "hello there", "3", "end_key"]
    assert table[-1][:2] == ("trial_end", rows(log)[-1]["frame"])


def test_no_keys_from_what_is_not_a_terminal(tmp_path: Path) -> None:
    read, write = os.pipe()
    os.write(write, b" e")
    with os.fdopen(read) as stream:
        reader = KeyReader(stream)
        assert reader.open() is False
        assert reader.read() == ""
        reader.close()
    os.close(write)
    master, slave = os.openpty()  # a terminal, but not this process's controlling one
    with os.fdopen(slave) as stream:
        before = termios.tcgetattr(slave)
        assert KeyReader(stream).open() is False
        assert termios.tcgetattr(slave) == before
    os.close(master)
