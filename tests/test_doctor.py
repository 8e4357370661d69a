"""`avoidctl doctor`: every check passes on the virtual devices, and each fault of the
sensor, the arm, the calibration and the profile is named with what to do, exit 1,
with nothing moved."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from test_arm_health import HEALTH_CASES, HEALTH_IDS

from avoidctl.devices import atom
from avoidctl.devices.virtual.arduino import VirtualArduino, apply_fault
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from conftest import DEFAULT_PROFILE, run_cli
from harness import NEUTRAL, hand_at

MOVES = {atom.SEND_ANGLES, atom.POWER_ON, atom.FOCUS_SERVO, atom.RELEASE_ALL, atom.STOP}


def doctor(*args: str, cwd: Path | None = None) -> tuple[int, dict[str, Any]]:
    result = run_cli("doctor", "--json", *args, cwd=cwd)
    assert result.returncode in (0, 1), result.stderr
    assert "Traceback" not in result.stderr
    report: dict[str, Any] = json.loads(result.stdout)
    assert report["ok"] == (result.returncode == 0)
    return result.returncode, report


def failed(report: dict[str, Any]) -> list[dict[str, Any]]:
    return [c for c in report["checks"] if not c["ok"]]


def test_doctor_sim_passes_every_check(tmp_path: Path) -> None:
    code, report = doctor("--sim", cwd=tmp_path)
    assert code == 0, failed(report)
    checks = [c["check"] for c in report["checks"]]
    for check in ("sensor lines", "sensor rate", "calibration", "firmware", "power", "angles"):
        assert check in checks
    assert {"servos", "temperature", "errors", "profile", "extra fit"} <= set(checks)
    table = run_cli("doctor", "--sim", cwd=tmp_path)
    assert table.returncode == 0 and "all checks passed" in table.stdout
    assert "what to do" in table.stdout


@pytest.mark.parametrize(
    ("fault", "words"),
    [
        ("count:3", "add to the profile: sensors: {count: 3}"),
        ("garbage", "none a reading"),
        ("silent-after:0", "sent nothing in 1.5 s"),
    ],
)
def test_doctor_names_each_sensor_fault(tmp_path: Path, fault: str, words: str) -> None:
    with VirtualArduino(hand_at(30.0)) as sensor:
        apply_fault(sensor, fault)
        code, report = doctor(
            "--sensor", sensor.path, "--arm", "none", "-p", _quick_profile(tmp_path)
        )
    assert code == 1
    bad = failed(report)
    assert [c["check"] for c in bad] == ["sensor lines"]
    assert words in bad[0]["result"] + ": " + bad[0]["fix"]


def _quick_profile(folder: Path) -> str:
    """The default profile with a start that waits 1.5 s for the sensor's first line."""
    text = DEFAULT_PROFILE.read_text().replace("lost_after_s: 5 ", "lost_after_s: 1.5 ")
    path = folder / "quick.yaml"
    path.write_text(text.replace("name: default", "name: quick"))
    return str(path)


@pytest.mark.parametrize(("make", "check", "words"), HEALTH_CASES, ids=HEALTH_IDS)
def test_doctor_names_each_arm_fault_and_moves_nothing(
    make: Callable[[VirtualMyCobot], None], check: str, words: str
) -> None:
    with VirtualArduino(hand_at(30.0)) as sensor, VirtualMyCobot(angles=NEUTRAL) as arm:
        make(arm)
        code, report = doctor("--sensor", sensor.path, "--arm", arm.path)
        sent = set(arm.commands())
    assert code == 1
    bad = failed(report)
    assert [c["check"] for c in bad] == [check]
    assert words in bad[0]["result"] + ": " + bad[0]["fix"]
    assert not sent & MOVES


def test_doctor_names_a_port_in_use(tmp_path: Path) -> None:
    with VirtualArduino(hand_at(30.0)) as sensor, VirtualMyCobot(angles=NEUTRAL) as arm:
        arm.hold_port()
        code, report = doctor("--sensor", sensor.path, "--arm", arm.path)
    bad = failed(report)
    assert code == 1 and [c["check"] for c in bad] == ["arm"]
    assert "in use by PID" in bad[0]["result"]


def test_doctor_names_an_implausible_calibration_and_a_bad_profile(tmp_path: Path) -> None:
    odd = tmp_path / "odd.json"
    odd.write_text(json.dumps({"scale": 1000.0, "offset_cm": 5000.0}))
    with VirtualArduino(hand_at(30.0)) as sensor:
        code, report = doctor("--sensor", sensor.path, "--arm", "none", "--calibration", str(odd))
    bad = failed(report)
    assert code == 1 and [c["check"] for c in bad] == ["calibration"]
    assert "scale: 1000 is outside 0.8..1.25" in bad[0]["result"]
    profile = tmp_path / "bad.yaml"
    profile.write_text(DEFAULT_PROFILE.read_text().replace("decay: 0.7 ", "decay: 1.7 "))
    code, report = doctor("--sim", "-p", str(profile))
    assert code == 1 and [c["check"] for c in failed(report)] == ["profile"]
    assert "bad.yaml:" in failed(report)[0]["result"] and "decay" in failed(report)[0]["result"]


def test_doctor_without_boards_says_what_to_plug_in(tmp_path: Path) -> None:
    code, report = doctor("--arm", "none", cwd=tmp_path)
    bad = {c["check"]: c for c in failed(report)}
    assert code == 1 and set(bad) == {"USB boards", "sensor"}
    assert "no Arduino or M5 on USB" in bad["USB boards"]["result"]
    assert "no Arduino found on USB" in bad["sensor"]["result"]


def test_a_missing_extra_is_named_not_failed(tmp_path: Path) -> None:
    hide = "import sys; sys.modules['scipy'] = None; from avoidctl.cli import main; main()"
    done = subprocess.run(
        [sys.executable, "-c", hide, "doctor", "--sim", "--json"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    fit = next(c for c in json.loads(done.stdout)["checks"] if c["check"] == "extra fit")
    assert fit["ok"] and fit["result"].startswith("not installed")
    assert fit["fix"] == "pip install 'avoidctl[fit]'"


def test_doctor_holds_the_arm_to_the_profiles_temperature_limit(tmp_path: Path) -> None:
    """As a run would: a profile allowing 35 degC fails the virtual arm's 31-37 degC."""
    profile = tmp_path / "cool.yaml"
    text = DEFAULT_PROFILE.read_text().replace("max_servo_temp_c: 65 ", "max_servo_temp_c: 35 ")
    profile.write_text(text.replace("name: default", "name: cool"))
    with VirtualArduino(hand_at(30.0)) as sensor, VirtualMyCobot(angles=NEUTRAL) as arm:
        code, report = doctor("--sensor", sensor.path, "--arm", arm.path, "-p", str(profile))
    bad = failed(report)
    assert code == 1 and [c["check"] for c in bad] == ["temperature"]
    assert "robot.max_servo_temp_c of 35" in bad[0]["result"]
