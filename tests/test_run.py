"""`avoidctl run` end to end: a real process, the real pyserial and pymycobot, virtual
devices on ptys, real signals."""

from __future__ import annotations

import csv
import itertools
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from avoidctl.devices.atom import STOP
from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.records.frame_log import FRAME_COLUMNS
from conftest import DEFAULT_PROFILE, run_cli
from harness import MAX_STEP, NEUTRAL, assert_arm_safe, finish, hand_at, rows, start_run, wait_rows


def test_run_end_to_end_and_replay_matches(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0), noise=True) as sensor, VirtualMyCobot() as arm:
        proc = start_run(sensor.path, arm.path, log, "--duration", "5")
        code, out, err = finish(proc)
        assert code == 0, err
        # it went from its power-on pose (all zeros) to neutral in enveloped steps
        assert_arm_safe(arm, start=[0.0] * 6)
        first_frame = next(i for i, (t, _) in enumerate(arm.sent_targets()) if t == NEUTRAL)
        assert first_frame >= 50 / MAX_STEP - 1
    assert "strike after 0.3 s" in out and "Ctrl-C" in out  # the briefing
    frames = rows(log)
    assert 49 <= len(frames) <= 51
    assert [int(r["frame"]) for r in frames] == list(range(1, len(frames) + 1))
    phases = {r["phase"] for r in frames}
    assert {"endurance", "avoidance"} <= phases
    assert any(r["event"] == "avoid" and r["motion"] == "strike" for r in frames)
    times = [float(r["time_s"]) for r in frames]
    # each frame starts at its deadline or after, never before (how late is the bench's
    # business, bench/loop.py: no timing bound here, a loaded machine is no fault)
    assert all(t >= k / 10 - 1e-9 for k, t in enumerate(times))
    assert all(a < b for a, b in itertools.pairwise(times))
    # replaying the run log reproduces it exactly
    replayed = tmp_path / "replayed.csv"
    assert (
        run_cli("replay", str(log), "-r", "friend", "-d", "high", "--out", str(replayed)).returncode
        == 0
    )
    for a, b in zip(frames, rows(replayed), strict=True):
        for column in ("n", "s", "phase", "motion", "intensity", "event", "target_j2", "speed"):
            assert a[column] == b[column], (a["frame"], column)
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 0 and side["end_reason"] == "duration"
    assert side["ports"] == {"sensor": sensor.path, "sensor_serial_number": None, "arm": arm.path}
    assert side["profile"]["relationships"]["friend"]["tolerance"] == 0.75
    assert side["timing"]["frames"] == len(frames) and side["sensor"]["readings"] > 40
    assert side["briefing"][0].startswith("Personality: default")


@pytest.mark.parametrize(
    ("sig", "status"),
    [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGQUIT, 131)],
)
def test_signals_stop_at_neutral(
    tmp_path: Path, arm: VirtualMyCobot, sig: int, status: int
) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log)
        wait_rows(log, 25)
        proc.send_signal(sig)
        code, _out, err = finish(proc)
    assert code == status, err
    assert "Traceback" not in err
    assert_arm_safe(arm)
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == status and side["end_reason"] == signal.Signals(sig).name
    assert "ended_at" in side and len(rows(log)) == side["frames"] >= 25


def test_log_survives_kill_9(tmp_path: Path, arm: VirtualMyCobot) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log)
        wait_rows(log, 30)
        proc.kill()
        proc.wait(timeout=10)
    frames = rows(log)
    assert len(frames) >= 30
    assert [int(r["frame"]) for r in frames] == list(range(1, len(frames) + 1))
    with log.open(newline="") as handle:
        assert all(len(row) == len(FRAME_COLUMNS) for row in csv.reader(handle))
    assert log.read_text().endswith("\n")


def test_vanished_sensor_exits_3_with_the_arm_at_neutral(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    log = tmp_path / "run.csv"
    # through a link, as a USB device has a name of its own: a pty number freed by the
    # unplug may be handed to another pty, which the run must not take for the sensor
    sensor = VirtualArduino(hand_at(10.0), link=tmp_path / "ttyACM-virtual").start()
    try:
        proc = start_run(sensor.path, arm.path, log)
        wait_rows(log, 25)
        sensor.unplug()
        lost_at = len(rows(log))
        code, out, err = finish(proc)
    finally:
        sensor.stop()
    assert code == 3, err
    assert "sensor" in err and "did not come back" in err
    assert "sensor lost" in out
    assert_arm_safe(arm)
    frames = rows(log)
    assert len(frames) >= lost_at + 25  # the loop kept its frames while it tried to reopen
    assert frames[-1]["distance_raw_cm"] == "" and frames[-1]["target_j2"] == "-10.0"


def test_replugged_sensor_resumes(tmp_path: Path, arm: VirtualMyCobot) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0), link=tmp_path / "ttyACM-virtual") as sensor:
        proc = start_run(sensor.path, arm.path, log, "--duration", "6")
        wait_rows(log, 20)
        sensor.unplug()
        time.sleep(1.0)
        sensor.replug()
        code, _out, err = finish(proc)
    assert code == 0, err
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["sensor"]["reconnects"] == 1
    assert rows(log)[-1]["distance_raw_cm"] == "10.0"
    assert_arm_safe(arm)


def test_silent_arm_exits_4(tmp_path: Path, arm: VirtualMyCobot) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log)
        wait_rows(log, 20)
        arm.silent = True
        sent_before = len(arm.sent_targets())
        code, _out, err = finish(proc)
    assert code == 4, err
    assert "the arm is lost" in err and "stopped answering" in err
    # it stopped commanding within about a second (10 frames), never resending a move
    assert len(arm.sent_targets()) - sent_before <= 13
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 4 and len(rows(log)) == side["frames"]


def test_swapped_ports_are_named(tmp_path: Path, arm: VirtualMyCobot) -> None:
    """The Arduino's port given as the arm's (and the arm's as the sensor's): the sensor
    port sends nothing, and the run stops before the arm is touched, asking whether it is
    the Arduino's port; given the Arduino's as the arm's alone, the arm does not answer,
    and the message says what arrived there and which option to fix."""
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        code, _out, err = finish(
            start_run(arm.path, sensor.path, log, "--set", "sensor.lost_after_s=2")
        )
        assert code == 3, err
        assert f"the sensor on {arm.path} sent nothing in 2.0 s" in err
        assert "is this the Arduino's port?" in err and "Traceback" not in err
        assert not log.exists() and not arm.commands()  # nothing was sent to anything
        with VirtualArduino(hand_at(10.0)) as other:
            code, _out, err = finish(start_run(other.path, sensor.path, log))
    assert code == 4, err
    assert "does not answer" in err and "not the arm's protocol" in err
    assert "--arm" in err and "--sensor" in err and "Traceback" not in err


def test_closed_output_stops_the_run_safely_and_says_why(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    """`avoidctl run | head`: once nobody reads its output, the run stops as on any
    stop (the arm halts, returns to neutral, stays held) and the sidecar says why."""
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log, "--duration", "20", live=True)
        assert proc.stdout is not None
        wait_rows(log, 15)
        proc.stdout.close()  # the reader is gone: the next line of the live view fails
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 1 and "BrokenPipeError" in side["end_reason"]
    assert len(rows(log)) == side["frames"] < 200
    assert_arm_safe(arm)


def test_late_arm_keeps_running_without_double_sends(tmp_path: Path, arm: VirtualMyCobot) -> None:
    arm.late_s = 0.6
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        code, _out, err = finish(start_run(sensor.path, arm.path, log, "--duration", "4"))
    assert code == 0, err
    sends = arm.sent_targets()
    streamed = [t for t in sends[1:-1]]
    assert all(a != b for a, b in itertools.pairwise(streamed)), "a move was sent twice"
    frames_with_new_target = len(
        {(*tuple(float(r[f"target_j{j}"]) for j in range(1, 7)), r["speed"]) for r in rows(log)}
    )
    assert len(streamed) <= frames_with_new_target + 1


def test_sim_shows_endurance_and_avoidance_within_10_s(tmp_path: Path) -> None:
    log = tmp_path / "sim.csv"
    result = run_cli(
        "run",
        "--sim",
        "--duration",
        "10",
        "--no-live",
        "--log",
        str(log),
        "-r",
        "friend",
        "-d",
        "high",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    frames = rows(log)
    assert {"endurance", "avoidance"} <= {r["phase"] for r in frames}
    assert "run ended (duration)" in result.stdout


def test_profile_edit_takes_effect_and_bad_edit_is_kept_out(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    profile = tmp_path / "mine.yaml"
    text = DEFAULT_PROFILE.read_text()
    profile.write_text(text)
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(30.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log, "--profile", str(profile), "--duration", "7")
        wait_rows(log, 10)
        profile.write_text(text.replace("decay: 0.7 ", "decay: 7.0 ", 1))  # invalid: kept out
        wait_rows(log, 25)
        profile.write_text(text.replace("    tolerance: 0.75 ", "    tolerance: 2.9  ", 1))
        wait_rows(log, 45)
        code, out, err = finish(proc)
    assert code == 0, err
    assert "profile edit rejected" in out and "decay" in out
    assert "profile reloaded" in out
    frames = rows(log)
    assert any(r["event"] == "avoid" for r in frames[:25])
    # after the reload (within a second of the edit) a friend at 30 cm is only endured
    assert all(r["phase"] == "endurance" for r in frames[-15:])


def test_unwritable_log_folder_exits_2(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = run_cli("run", "--sim", "--duration", "1", "--log", str(blocker / "run.csv"))
    assert result.returncode == 2 and "cannot write the run log" in result.stderr


def test_bad_sensor_port_exits_2(tmp_path: Path) -> None:
    result = run_cli(
        "run", "--sensor", str(tmp_path / "nope"), "--arm", "none", "--duration", "1", cwd=tmp_path
    )
    assert result.returncode == 2 and "cannot open the sensor port" in result.stderr
    assert "Traceback" not in result.stderr


def test_run_without_arm(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        code, _out, err = finish(start_run(sensor.path, "none", log, "--duration", "2"))
    assert code == 0, err
    assert 19 <= len(rows(log)) <= 21


def test_help_explains_exit_statuses() -> None:
    result = run_cli("run", "--help")
    assert result.returncode == 0
    for words in ("--sim", "--duration", "130", "143", "--arm", "none"):
        assert words in result.stdout


def test_sim_mycobot_command_serves_pymycobot(tmp_path: Path) -> None:
    from pymycobot import MyCobot280

    proc = subprocess.Popen(
        [sys.executable, "-m", "avoidctl", "sim", "mycobot"], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        banner = proc.stdout.readline()
        port = banner.split(" on ")[1].split()[0]
        cobot = MyCobot280(port, 1000000)
        assert cobot.power_on() == 1 and cobot.is_power_on() == 1
        assert cobot.send_angles([0, -10, -50, -30, 0, 0], 80) == 1
        time.sleep(1.0)
        assert cobot.get_angles() == NEUTRAL
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=5) == 0


def test_sim_arduino_command_streams_the_scene(tmp_path: Path) -> None:
    log = tmp_path / "scene.csv"
    log.write_text("distance_cm\n" + "55.5\n" * 50)
    proc = subprocess.Popen(
        [sys.executable, "-m", "avoidctl", "sim", "arduino", "--scenario", str(log)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        port = proc.stdout.readline().split(" on ")[1].split()[0]
        with serial.Serial(port, 115200, timeout=1) as handle:
            handle.readline()
            assert handle.readline() == b"55.5\r\n"
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=5) == 0


def test_run_log_replays_under_the_runs_own_settings(tmp_path: Path, arm: VirtualMyCobot) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(
            sensor.path, arm.path, log, "--duration", "3", "--set", "friend.max_dislike=2"
        )
        assert finish(proc)[0] == 0
    data = json.loads(run_cli("replay", str(log), "--json").stdout)  # no -r, -d, --set given
    assert (data["relationship"], data["dominance"]) == ("friend", "high")
    motions = {r["motion"] for r in rows(log) if r["event"] == "avoid"}
    assert motions == {"strike"} and data["avoidances"][0]["motion"] == "strike"
    first = next(r for r in rows(log) if r["event"] == "avoid")
    assert data["avoidances"][0]["intensity"] == float(first["intensity"])  # e_max 2 from --set


def test_unopenable_arm_port_exits_2_before_logging(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        code, _out, err = finish(
            start_run(sensor.path, str(tmp_path / "no-arm"), log, "--duration", "1")
        )
    assert code == 2 and "cannot open the arm port" in err and "--arm none" in err
    assert not log.exists() and not log.with_suffix(".run.json").exists()


def test_existing_log_is_never_overwritten(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    log.write_text("precious\n")
    result = run_cli("run", "--sim", "--duration", "1", "--log", str(log))
    assert result.returncode == 2 and "already exists" in result.stderr
    assert log.read_text() == "precious\n"


def test_sim_refuses_ports_and_duration_must_be_positive() -> None:
    result = run_cli("run", "--sim", "--arm", "/dev/ttyAMA0", "--duration", "1")
    assert result.returncode == 2 and "leave out --sensor and --arm" in result.stderr
    result = run_cli("run", "--sim", "--duration", "0")
    assert result.returncode == 2 and "--duration" in result.stderr


def test_reloads_are_recorded_in_the_sidecar(tmp_path: Path, arm: VirtualMyCobot) -> None:
    profile = tmp_path / "mine.yaml"
    text = DEFAULT_PROFILE.read_text()
    profile.write_text(text)
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(30.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log, "--profile", str(profile), "--duration", "8")
        wait_rows(log, 10)
        profile.write_text(text.replace("    tolerance: 0.75 ", "    tolerance: 2.9  ", 1))
        code, out, _err = finish(proc)
    assert code == 0 and "now: A hand held at 30 cm" in out
    reloads = json.loads(log.with_suffix(".run.json").read_text())["reloads"]
    assert (
        len(reloads) == 1 and reloads[0]["profile"]["relationships"]["friend"]["tolerance"] == 2.9
    )
    # read within a second of the edit, applied when the strike under way (frames 12-56
    # at 30 cm) has played out
    frames = rows(log)
    at = reloads[0]["frame"]
    assert frames[at - 1]["phase"] == "avoidance" and frames[at]["phase"] != "avoidance"


def test_a_stop_signal_on_the_way_back_to_neutral_is_still_a_stop(tmp_path: Path) -> None:
    """Ctrl-C after the last frame, while the arm returns from a strike to neutral: the
    return completes, and the run ends with 130 and says SIGINT, not "duration" and 0
    (a study would otherwise start its next trial)."""
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(5.0), noise=False) as sensor, VirtualMyCobot(angles=NEUTRAL) as arm:
        proc = start_run(sensor.path, arm.path, log, "--duration", "3")
        deadline = time.monotonic() + 30
        while STOP not in arm.commands() and time.monotonic() < deadline:
            time.sleep(0.01)  # the loop has ended: the arm is halted, then glides back
        proc.send_signal(signal.SIGINT)
        code, out, err = finish(proc)
        assert code == 130, err
        assert_arm_safe(arm)
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["end_reason"] == "SIGINT" and side["exit_status"] == 130
    # 3 s of deadlines: a frame each or, on a machine too busy to keep up, a skipped one
    assert len(rows(log)) + side["timing"]["skipped_deadlines"] == 30
    assert "run ended (SIGINT)" in out


def test_the_briefing_says_when_nothing_moves(tmp_path: Path) -> None:
    """--arm none: the briefing's last line says nothing moves, not that the arm returns
    to neutral."""
    with VirtualArduino(hand_at(30.0)) as sensor:
        code, out, err = finish(
            start_run(sensor.path, "none", tmp_path / "run.csv", "--duration", "1")
        )
    assert code == 0, err
    assert "No arm (--arm none): nothing moves" in out and "The arm returns" not in out
