"""Fault injection with the virtual devices: each fault, its documented outcome.

For every case: no target outside the envelope (or stepping too far) ever reaches the
arm, the arm ends at neutral and held when it can still be reached, the exit status is
the documented one, and the log holds every frame up to the end. (Signals, kill -9, a
vanished or replugged sensor, a silent or late arm and an unwritable log folder are in
test_run.py; the fault table of docs/robot.md lists them all.)
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from harness import (
    assert_arm_safe,
    assert_targets_in_envelope,
    finish,
    hand_at,
    rows,
    start_run,
    wait_rows,
)


def stall(sensor: VirtualArduino, _arm: VirtualMyCobot) -> None:
    sensor.stall(2.0)


def flood(sensor: VirtualArduino, _arm: VirtualMyCobot) -> None:
    sensor.flood(10.0)


def garbage(sensor: VirtualArduino, _arm: VirtualMyCobot) -> None:
    sensor.garbage = True


def spikes(sensor: VirtualArduino, _arm: VirtualMyCobot) -> None:
    sensor.spikes = True


def wrong_code(_sensor: VirtualArduino, arm: VirtualMyCobot) -> None:
    arm.wrong_code = True


def vanish(_sensor: VirtualArduino, arm: VirtualMyCobot) -> None:
    arm.vanish()


Fault = Callable[[VirtualArduino, VirtualMyCobot], None]
SENSOR_FAULTS = [(stall, "missing"), (flood, "flood"), (garbage, "garbage"), (spikes, "spikes")]


@pytest.mark.parametrize(("fault", "kind"), SENSOR_FAULTS, ids=[k for _, k in SENSOR_FAULTS])
def test_sensor_faults_keep_the_run_going_safely(
    tmp_path: Path, arm: VirtualMyCobot, fault: Fault, kind: str
) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log, "--duration", "6")
        wait_rows(log, 20)
        fault(sensor, arm)
        code, _out, err = finish(proc)
    assert code == 0, err
    assert_arm_safe(arm)
    frames = rows(log)
    side = json.loads(log.with_suffix(".run.json").read_text())
    # 6 s of deadlines, each a frame or, on a machine too busy to keep up, a skipped one
    assert [int(r["frame"]) for r in frames] == list(range(1, len(frames) + 1))
    assert 59 <= len(frames) + side["timing"]["skipped_deadlines"] <= 61
    after = frames[25:]
    if kind == "missing":  # 2 s without a line: held 0.5 s, then nobody there, then back
        blank = [r for r in frames if r["distance_raw_cm"] == ""]
        assert len(blank) >= 17 and {r["distance_cm"] for r in blank} == {"10.0", "700.0"}
        assert frames[-1]["distance_raw_cm"] == "10.0"
    elif kind == "flood":  # ten times the lines, still one reading per frame
        assert side["sensor"]["readings"] > 3 * len(frames)
        times = [float(r["time_s"]) for r in frames]
        without = [
            (k + 1, round(times[k] - times[k - 1], 4))
            for k in range(25, len(frames))
            if frames[k]["distance_raw_cm"] != "10.0"
        ]
        # a frame that comes right after a late one (a catch-up, on a busy machine) can
        # find no line yet, as no reader avoids: the held reading covers it. Any other
        # frame without a reading is lines left unread.
        late = [(k, gap) for k, gap in without if gap >= 0.05]
        assert not late, f"frames without a reading (frame, s since the one before): {late}"
        assert all(r["distance_cm"] == "10.0" for r in after)
    elif kind == "garbage":  # every line rejected and counted; the frames count as missing
        assert side["sensor"]["bad_lines"] > 20
        assert all(r["distance_raw_cm"] == "" for r in after[10:])
        assert after[-1]["phase"] == "idle"
    else:  # ~3300 cm spikes clamp to 700 cm: nobody there
        assert all(r["distance_cm"] == "700.0" for r in after[5:])
        assert after[-1]["phase"] == "idle"


@pytest.mark.parametrize("fault", [wrong_code, vanish], ids=["wrong-code", "vanish"])
def test_arm_faults_end_the_run_with_status_4(
    tmp_path: Path, arm: VirtualMyCobot, fault: Fault
) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log)
        wait_rows(log, 20)
        sent_before = len(arm.sent_targets())
        fault(sensor, arm)
        started = time.monotonic()
        code, _out, err = finish(proc)
    assert code == 4, err
    assert time.monotonic() - started < 10
    assert "the arm is lost" in err
    assert len(arm.sent_targets()) - sent_before <= 13  # stopped commanding within ~1 s
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 4 and len(rows(log)) == side["frames"] >= 20
    # what did reach it was inside the envelope, and it was never released
    assert_targets_in_envelope(arm)
    assert arm.state.servos_held
