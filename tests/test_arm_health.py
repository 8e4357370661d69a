"""The arm's health: the virtual 280 answers as the firmware does and fails as real ones
do, and each failure ends in its own line and exit status with the arm safe.

pymycobot's own ``MyCobot280`` talks to ``VirtualMyCobot`` on a pty; the runs are real
``python -m avoidctl`` processes. At connect nothing may move (no target sent, servos
never released); mid-run a fault halts the arm and brings it back to neutral, held.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from avoidctl.devices import atom
from avoidctl.devices.arm import MyCobotArm
from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import STALE_ANGLES, VirtualMyCobot, apply_fault
from conftest import run_cli
from harness import NEUTRAL, assert_arm_safe, finish, hand_at, rows, start_run, wait_rows

MOVES = (atom.SEND_ANGLES, atom.SEND_ANGLE)


@pytest.fixture
def cobot() -> Iterator[tuple[Any, VirtualMyCobot]]:
    """pymycobot's MyCobot280 on a virtual 280 at neutral, powered on."""
    from pymycobot import MyCobot280

    with VirtualMyCobot(angles=NEUTRAL) as device:
        mc = MyCobot280(device.path, 1_000_000)
        mc.power_on()
        yield mc, device
        mc._serial_port.close()


def test_the_virtual_arm_answers_the_health_queries_as_the_firmware(
    cobot: tuple[Any, VirtualMyCobot],
) -> None:
    """pymycobot parses each answer into what a 280 gives; a command the device does not
    know (get_coords) gets no answer, so pymycobot gives -1 as for a firmware without it."""
    mc, device = cobot
    assert mc.get_system_version() == 7.3
    assert mc.is_power_on() == 1
    assert mc.get_angles() == NEUTRAL
    assert mc.is_all_servo_enable() == 1 and mc.is_servo_enable(3) == 1
    assert mc.get_servo_temps() == device.state.temps_c
    assert mc.get_servo_voltages() == [v / 10 for v in device.state.voltages_dv]
    assert mc.get_error_information() == 0
    device.error_code, device.unplugged_servo = 17, 3
    assert mc.get_error_information() == 17
    assert mc.is_all_servo_enable() == 0 and mc.is_servo_enable(3) == 0
    assert mc.is_servo_enable(2) == 1
    assert mc.get_coords() == -1
    assert device.commands().count(0x23) == 3  # get_coords: tried three times, unanswered


def test_one_joint_moves_at_its_speed_and_is_moving_says_so(
    cobot: tuple[Any, VirtualMyCobot],
) -> None:
    """send_angle moves J1 alone, at speed 20 = 30 deg/s: readings on the way, never ahead
    of the speed, is_moving 1 until it is there and 0 after."""
    mc, _device = cobot
    assert mc.is_moving() == 0
    sent = time.monotonic()
    mc.send_angle(1, 60, 20)
    on_the_way = []
    deadline = time.monotonic() + 30
    while (angles := mc.get_angles())[0] < 60:
        moving = mc.is_moving()
        elapsed = time.monotonic() - sent
        assert angles[0] <= 30 * elapsed + 0.5, "faster than speed 20 allows"
        on_the_way.append((angles[0], moving))
        assert time.monotonic() < deadline, "J1 never got to 60"
        time.sleep(0.05)
    assert angles == [60.0, *NEUTRAL[1:]]
    assert any(0 < j1 < 60 for j1, _ in on_the_way)
    # is_moving is asked just after each reading: the last may come once J1 is there
    assert all(moving == 1 for j1, moving in on_the_way[:-1] if 0 < j1 < 60)
    assert mc.is_moving() == 0


def health_of(device: VirtualMyCobot) -> list[Any]:
    arm = MyCobotArm(device.path, reply_timeout_s=0.5)
    arm.open()
    try:
        return arm.health()
    finally:
        arm.close()


def unplugged_j3(device: VirtualMyCobot) -> None:
    device.unplugged_servo = 3


def hot_j2(device: VirtualMyCobot) -> None:
    device.state.temps_c[1] = 72


def collided(device: VirtualMyCobot) -> None:
    device.error_code = 17


def fault(spec: str) -> Callable[[VirtualMyCobot], None]:
    return lambda device: apply_fault(device, spec)


HEALTH_CASES = [
    (fault("minus-one"), "arm answers", "not powered or not answering (pymycobot gives -1)"),
    (fault("empty-angles"), "angles", "Transponder -> USB UART"),
    (fault("stale-firmware"), "angles", "flash the latest Atom firmware with myStudio"),
    (fault("out-of-range"), "angles", "move joint J1 by hand into [-168, 168]"),
    (unplugged_j3, "servos", "servo J3 does not answer the Atom"),
    (hot_j2, "temperature", "servo J2 is at 72 degC, above the profile's"),
    (collided, "errors", "error 17: collision protection tripped"),
]
HEALTH_IDS = ["minus-one", "empty-angles", "stale", "out-of-range", "servo", "hot", "error"]


@pytest.mark.parametrize(("make", "check", "words"), HEALTH_CASES, ids=HEALTH_IDS)
def test_health_names_each_failure_once_and_moves_nothing(
    make: Callable[[VirtualMyCobot], None], check: str, words: str
) -> None:
    """health() alone, as doctor calls it after open(): one failing check with its fix;
    queries only (no power, no servo, no move command reaches the arm)."""
    with VirtualMyCobot(angles=NEUTRAL) as device:
        device.state.powered = True
        make(device)
        findings = health_of(device)
        sent = set(device.commands())
    failed = [f for f in findings if not f.ok]
    assert [f.check for f in failed] == [check], [f.line() for f in findings]
    assert words in failed[0].line()
    assert not sent & {*MOVES, atom.POWER_ON, atom.FOCUS_SERVO, atom.RELEASE_ALL}


def test_a_healthy_arm_passes_every_check() -> None:
    with VirtualMyCobot(angles=NEUTRAL) as device:
        device.state.powered = True
        findings = health_of(device)
    assert [f.check for f in findings] == [
        "firmware",
        "power",
        "angles",
        "servos",
        "temperature",
        "voltage",
        "errors",
    ]
    assert all(f.ok for f in findings), [f.line() for f in findings]
    assert findings[0].result == "Atom firmware 7.3"


CONNECT_CASES = [
    ("minus-one", "the arm is lost", "not powered or not answering"),
    ("empty-angles", "the arm cannot be driven", "the M5's screen must be on Transponder"),
    ("stale-firmware", "the arm cannot be driven", "flash the latest Atom firmware"),
    ("out-of-range", "the arm cannot be driven", "J1 is at 178 deg, outside the 280's range"),
]


@pytest.mark.parametrize(
    ("spec", "kind", "words"), CONNECT_CASES, ids=[c[0] for c in CONNECT_CASES]
)
def test_a_run_on_an_unfit_arm_ends_before_anything_moves(
    tmp_path: Path, spec: str, kind: str, words: str
) -> None:
    """Exit 4 and one line naming the cause and the fix; no target reached the arm, the
    servos were never released, and no log is left (no frame ran)."""
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(300.0)) as sensor, VirtualMyCobot(angles=NEUTRAL) as arm:
        apply_fault(arm, spec)
        code, _out, err = finish(start_run(sensor.path, arm.path, log, "--duration", "5"))
        sent = arm.commands()
    assert code == 4, err
    lines = [ln for ln in err.splitlines() if ln.startswith("avoidctl:")]
    assert len(lines) == 1 and kind in lines[0] and words in lines[0], err
    assert "Traceback" not in err and "Has invalid angle value" not in err
    assert not set(sent) & {*MOVES, atom.RELEASE_ALL}
    assert not log.exists()


def test_the_profile_sets_the_temperature_limit(tmp_path: Path, arm: VirtualMyCobot) -> None:
    """robot.max_servo_temp_c 35 with J2 at 37 degC: refused at connect, nothing moved."""
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(300.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log, "--set", "robot.max_servo_temp_c=35")
        code, _out, err = finish(proc)
    assert code == 4, err
    assert "servo J2 is at 37 degC, above the profile's robot.max_servo_temp_c of 35" in err
    assert not set(arm.commands()) & {*MOVES, atom.RELEASE_ALL}


def heat_j2(arm: VirtualMyCobot) -> None:
    arm.hot_after_s = 0.0


def collide(arm: VirtualMyCobot) -> None:
    arm.error_code = 17


MID_RUN = [
    (heat_j2, "servo J2 is at 72 degC, above the profile's robot.max_servo_temp_c of 65"),
    (collide, "the arm reports error 17: collision protection tripped"),
]


@pytest.mark.parametrize(("make", "words"), MID_RUN, ids=["servo-hot", "error-info"])
def test_a_fault_mid_run_halts_and_returns_to_neutral(
    tmp_path: Path, arm: VirtualMyCobot, make: Callable[[VirtualMyCobot], None], words: str
) -> None:
    """Mid-avoidance (a hand at 10 cm), the health poll finds the fault: the arm halts,
    goes back to neutral at low speed, held; exit 4, and the sidecar says why."""
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log, "--duration", "40")
        wait_rows(log, 20)
        with arm.lock:
            make(arm)
            at_fault = len(arm.received)
        code, _out, err = finish(proc)
    assert code == 4, err
    assert f"the arm reports a fault: {words}" in err and "returning to neutral" in err
    assert "Traceback" not in err
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 4 and side["end_reason"].startswith(f"arm fault: {words}")
    assert len(rows(log)) == side["frames"] >= 20
    after = arm.received[at_fault:]
    halted = next(i for i, r in enumerate(after) if r.cmd == atom.STOP)
    home = [r.data[12] for r in after[halted:] if r.cmd == atom.SEND_ANGLES]
    assert home and set(home) == {20}  # halted, then back at the profile's neutral speed
    assert_arm_safe(arm)


def test_a_port_held_by_another_process_is_refused_by_name(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    """The port's lock is taken (here by this test's process, serving the pty): exit 2,
    naming the holder, before anything is written to the arm."""
    arm.hold_port()
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(300.0)) as sensor:
        code, _out, err = finish(start_run(sensor.path, arm.path, log, "--duration", "3"))
    assert code == 2, err
    assert f"the port is in use by PID {os.getpid()} (" in err and "--arm" in err
    assert arm.commands() == []
    assert not log.exists()


def test_two_runs_on_one_arm_refuse_each_other(tmp_path: Path, arm: VirtualMyCobot) -> None:
    """The second run on the arm's port stops with exit 2, naming the first; the first
    keeps going until it is stopped, and ends as a stopped run does."""
    (tmp_path / "two").mkdir()
    first_log, second_log = tmp_path / "run.csv", tmp_path / "two" / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor, VirtualArduino(hand_at(10.0)) as other:
        # a fresh interpreter (the message names the holder by its command line), which
        # runs until stopped: never over before the second has tried
        first = start_run(sensor.path, arm.path, first_log, fresh=True)
        wait_rows(first_log, 10)
        code, _out, err = finish(start_run(other.path, arm.path, second_log, "--duration", "3"))
        first.send_signal(signal.SIGINT)
        first_code, _out1, first_err = finish(first)
    assert code == 2, err
    assert f"the port is in use by PID {first.pid} (" in err and "avoidctl run" in err
    assert first_code == 130, first_err
    assert arm.commands().count(atom.POWER_ON) == 1  # the second wrote nothing
    assert_arm_safe(arm)
    assert not second_log.exists()


def sim_mycobot(*args: str) -> tuple[subprocess.Popen[str], str]:
    """``avoidctl sim mycobot ARGS`` as a process, and the port it serves."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "avoidctl", "sim", "mycobot", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    banner = proc.stdout.readline()
    assert banner.startswith("virtual myCobot 280 on "), proc.stderr.read() if proc.stderr else ""
    return proc, banner.split()[4].rstrip(";")


def test_sim_mycobot_busy_names_the_sim(tmp_path: Path) -> None:
    proc, port = sim_mycobot("--fault", "busy")
    try:
        with VirtualArduino(hand_at(300.0)) as sensor:
            log = tmp_path / "run.csv"
            code, _out, err = finish(start_run(sensor.path, port, log, "--duration", "3"))
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert code == 2, err
    assert f"in use by PID {proc.pid} (" in err and "sim mycobot --fault busy" in err


def test_sim_mycobot_silent_after_and_start_pose(tmp_path: Path) -> None:
    """--start-pose puts the arm where the run finds it (J1 at 165: outside the profile's
    160, inside the 280's 168, so it is brought inside); --fault silent-after:S ends the
    run with exit 4 once it goes quiet."""
    pose = "165,-10,-50,-30,0,0"
    proc, port = sim_mycobot("--start-pose", pose, "--fault", "silent-after:15")
    try:
        with VirtualArduino(hand_at(300.0)) as sensor:
            log = tmp_path / "run.csv"
            code, out, err = finish(start_run(sensor.path, port, log, "--duration", "60"), 60)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert code == 4, err
    assert "outside the profile's limits: J1 165 deg (limits -160..160)" in out
    assert "the arm is lost: the arm stopped answering" in err
    frames = rows(log)
    assert frames and float(frames[0]["target_j1"]) == 0.0
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["exit_status"] == 4 and side["frames"] == len(frames)


def test_sim_mycobot_refuses_a_bad_fault_and_pose() -> None:
    for args, words in [
        (["--fault", "hot"], "unknown fault 'hot'; one of empty-angles"),
        (["--fault", "silent-after:-1"], "S must be seconds"),
        (["--start-pose", "1,2,3"], "give six angles"),
    ]:
        result = subprocess.run(
            [sys.executable, "-m", "avoidctl", "sim", "mycobot", *args],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert result.returncode == 2 and words in result.stderr, result.stderr


def test_pymycobot_reads_the_faults_as_from_a_real_280(
    cobot: tuple[Any, VirtualMyCobot],
) -> None:
    """An old firmware's fixed angles, whatever the pose; an arm that answers nothing
    gives -1 (pymycobot 4.0.7 gives -1 for get_angles with no angles too: only older
    pymycobot gave [])."""
    mc, device = cobot
    apply_fault(device, "stale-firmware")
    assert mc.get_angles() == STALE_ANGLES
    device.stale_firmware = False
    apply_fault(device, "empty-angles")
    assert mc.get_angles() == -1
    apply_fault(device, "minus-one")
    assert mc.is_power_on() == -1


def test_hand_guiding_an_unfit_arm_is_one_line_and_never_releases_it(tmp_path: Path) -> None:
    """`calibrate pose` (and `motions record`, through the same released_arm) on an arm
    with an old firmware: exit 4 with the fix, the servos never released."""
    assert run_cli("profiles", "new", "mine", cwd=tmp_path).returncode == 0
    with VirtualMyCobot(angles=NEUTRAL) as device:
        apply_fault(device, "stale-firmware")
        pose = ["calibrate", "pose", "--arm", device.path, "-p", "mine", "--yes"]
        result = run_cli(*pose, cwd=tmp_path)
        sent = device.commands()
    assert result.returncode == 4, result.stderr
    assert "the arm cannot be used" in result.stderr and "Traceback" not in result.stderr
    assert "flash the latest Atom firmware with myStudio" in result.stderr
    assert atom.RELEASE_ALL not in sent
