"""`run --realtime` and garbage collection kept out of the frames: what the run obtains
and records, the fallback when real-time priority is not permitted, and gc back on
however the loop ends. (No timing is asserted: bench/load.py measures the effect.)"""

from __future__ import annotations

import gc
import json
import os
import sys
from pathlib import Path
from typing import Any

import pytest

from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.live import realtime, timing
from avoidctl.live.realtime import FULL_GC_EVERY, GC_SLACK_S, FrameGc, raise_priority
from avoidctl.live.run import run
from avoidctl.live.setup import RunOptions
from conftest import pipeline, run_cli
from harness import assert_arm_safe, finish, hand_at, rows, start_run


def test_realtime_gets_fifo_or_says_what_it_got_instead(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        code, _out, err = finish(
            start_run(sensor.path, arm.path, log, "--duration", "1", "--realtime")
        )
    assert code == 0, err
    assert_arm_safe(arm)
    got = json.loads(log.with_suffix(".run.json").read_text())["realtime"]
    notes = [line for line in err.splitlines() if "--realtime" in line]
    if got.startswith("fifo:"):
        assert got == "fifo:10" and notes == []
    else:  # not permitted here: one line saying so, and the fallback recorded
        assert len(notes) == 1 and notes[0].startswith("avoidctl: --realtime: ")
        assert got == "none" or (got.startswith("nice:") and int(got[5:]) < 0)
    assert len(rows(log)) >= 5


def test_a_run_without_realtime_records_that_it_did_not_ask(tmp_path: Path) -> None:
    result = run_cli(
        "run", "--sim", "--duration", "0.5", "--no-live", "--log", "r.csv", cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr
    assert json.loads((tmp_path / "r.run.json").read_text())["realtime"] is None
    assert "--realtime" not in result.stderr


def test_run_help_lists_realtime() -> None:
    result = run_cli("run", "--help")
    assert result.returncode == 0
    assert "--realtime" in result.stdout and "SCHED_FIFO" in result.stdout


def _refused(*_args: Any) -> None:
    raise PermissionError(1, "Operation not permitted")


def test_fifo_when_permitted(monkeypatch: pytest.MonkeyPatch) -> None:
    asked: list[tuple[int, int, int]] = []
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(
        os,
        "sched_setscheduler",
        lambda pid, policy, p: asked.append((pid, policy, p.sched_priority)),
    )
    assert raise_priority() == ("fifo:10", None)
    # children (a profile reload) go back to normal priority
    assert asked == [(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, 10)]


def test_no_fifo_falls_back_to_nice_and_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    niceness = [0]

    def nice(step: int) -> int:
        niceness[0] += step
        return niceness[0]

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(os, "sched_setscheduler", _refused)
    monkeypatch.setattr(os, "nice", nice)
    got, note = raise_priority()
    assert got == "nice:-5"
    assert note is not None and "\n" not in note
    assert "SCHED_FIFO not permitted" in note and "nice -5 instead" in note


def test_as_much_nice_as_permitted(monkeypatch: pytest.MonkeyPatch) -> None:
    """An rlimit that allows nice -2 but no lower: -5, -4, -3 refused, -2 taken."""

    def nice(step: int) -> int:
        if step < -2:
            raise PermissionError(1, "Operation not permitted")
        return step

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(os, "sched_setscheduler", _refused)
    monkeypatch.setattr(os, "nice", nice)
    assert raise_priority()[0] == "nice:-2"


def test_nothing_permitted_runs_at_normal_priority_and_says_so(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(os, "sched_setscheduler", _refused)
    monkeypatch.setattr(os, "nice", _refused)
    got, note = raise_priority()
    assert got == "none"
    assert note is not None and "normal priority" in note and "\n" not in note


def test_not_on_linux_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "platform", "darwin")
    monkeypatch.setattr(os, "sched_setscheduler", _refused)  # never called off Linux
    monkeypatch.setattr(os, "nice", lambda step: step)
    got, note = raise_priority()
    assert got == "nice:-5" and note is not None and "Linux only" in note


def test_frame_gc_collects_between_frames_only_with_slack_and_when_due(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    collected: list[int] = []
    young = [0]
    collector = FrameGc()
    collector.start()
    try:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        monkeypatch.setattr(
            realtime.gc, "collect", lambda generation=2: collected.append(generation)
        )
        monkeypatch.setattr(realtime.gc, "get_count", lambda: (young[0], 0, 0))
        monkeypatch.setattr(realtime.gc, "get_threshold", lambda: (700, 10, 10))
        young[0] = 700  # as many new objects as CPython's own trigger
        collector.between_frames(GC_SLACK_S / 2)  # but no time left before the next frame
        assert collected == []
        collector.between_frames(GC_SLACK_S)
        assert collected == [1]
        young[0] = 699  # nothing due: nothing done
        for _ in range(FULL_GC_EVERY - 2):
            collector.between_frames(GC_SLACK_S)
        assert collected == [1]
        collector.between_frames(GC_SLACK_S)  # once in a while, everything not frozen
        assert collected == [1, 2]
    finally:
        monkeypatch.undo()
        collector.stop()
    assert gc.isenabled() and gc.get_freeze_count() == 0


def _options(tmp_path: Path) -> RunOptions:
    return RunOptions(
        sim=True, duration_s=0.5, live=False, log=tmp_path / "run.csv", command_line=["test"]
    )


def test_gc_is_back_on_after_the_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(pipeline("friend", "high"), _options(tmp_path)) == 0
    assert gc.isenabled() and gc.get_freeze_count() == 0
    assert "run ended (duration)" in capsys.readouterr().out


def test_gc_is_back_on_after_an_error_in_a_frame(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    seen: list[bool] = []

    def broken(*_args: Any) -> None:
        seen.append(gc.isenabled())
        raise RuntimeError("a bug in a frame")

    monkeypatch.setattr(timing.Timing, "add", broken)
    with pytest.raises(RuntimeError, match="a bug in a frame"):
        run(pipeline("friend", "high"), _options(tmp_path))
    assert seen == [False]  # it was off in the frame
    assert gc.isenabled() and gc.get_freeze_count() == 0
    capsys.readouterr()
