"""Helpers for end-to-end runs: `avoidctl run` as a real process against virtual devices."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import time
from pathlib import Path

from avoidctl.devices.atom import RELEASE_ALL
from avoidctl.devices.virtual.mycobot import VirtualMyCobot

NEUTRAL = [0.0, -10.0, -50.0, -30.0, 0.0, 0.0]
LIMITS = [(-160, 160), (-130, 130), (-140, 140), (-140, 140), (-145, 150), (-170, 170)]
MAX_STEP = 8.0


def hand_at(distance: float, seconds: float = 60) -> list[float | None]:
    return [400.0] * 5 + [distance] * int(seconds * 10)


def start_run(
    sensor: str, arm: str, log: Path, *args: str, live: bool = False
) -> subprocess.Popen[str]:
    env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(log.parent / "config")}
    command = [sys.executable, "-m", "avoidctl", "run", "--sensor", sensor, "--arm", arm]
    command += [] if live else ["--no-live"]
    command += ["--log", str(log), "-r", "friend", "-d", "high", *args]
    return subprocess.Popen(
        command, cwd=log.parent, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def start_study_run(
    study: Path, participant: str, sensor: str, *args: str
) -> subprocess.Popen[str]:
    """`avoidctl study run` of one participant, unattended, with no arm."""
    command = [sys.executable, "-m", "avoidctl", "study", "run", str(study), "-P", participant]
    command += ["--sensor", sensor, "--arm", "none", "--no-live", "--yes", *args]
    env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(study.parent / "config")}
    return subprocess.Popen(
        command,
        cwd=study.parent,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def run_simulated_participants(study: Path, participants: str, spec: str) -> None:
    """`avoidctl study run --participants FIRST-LAST --sim --yes --sim-participant SPEC`,
    to its end (several trials: longer than run_cli waits)."""
    command = ["study", "run", str(study), "--participants", participants, "--sim", "--yes"]
    done = subprocess.run(
        [sys.executable, "-m", "avoidctl", *command, "--no-live", "--sim-participant", spec],
        cwd=study.parent,
        env={**os.environ, "AVOIDCTL_CONFIG_DIR": str(study.parent / "config")},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr


def rows(log: Path) -> list[dict[str, str]]:
    if not log.exists():
        return []
    with log.open(newline="") as handle:
        return list(csv.DictReader(handle))


def wait_rows(log: Path, n: int, timeout_s: float = 20) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if len(rows(log)) >= n:
            return
        time.sleep(0.05)
    raise AssertionError(f"the log never reached {n} frames")


def finish(proc: subprocess.Popen[str], timeout_s: float = 30) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout_s)
    return proc.returncode, out, err


def assert_targets_in_envelope(arm: VirtualMyCobot, start: list[float] = NEUTRAL) -> None:
    """No target outside the envelope, nor stepping further than max_step_deg from the one
    before (the first from where the arm started)."""
    targets = arm.sent_targets()
    assert targets, "the arm received no target"
    previous = start
    for angles, speed in targets:
        assert 1 <= speed <= 80
        for j, (x, (lo, hi)) in enumerate(zip(angles, LIMITS, strict=True)):
            assert lo <= x <= hi, f"J{j + 1} {x}"
            assert abs(x - previous[j]) <= MAX_STEP + 0.011, f"J{j + 1} stepped {x - previous[j]}"
        previous = angles


def assert_arm_safe(arm: VirtualMyCobot, start: list[float] = NEUTRAL) -> None:
    """Targets in the envelope; powered, held, and at neutral at the end."""
    assert_targets_in_envelope(arm, start)
    assert arm.sent_targets()[-1][0] == NEUTRAL
    assert RELEASE_ALL not in arm.commands(), "the servos were released"
    assert arm.state.powered and arm.state.servos_held and arm.state.fresh_mode == 1
    assert max(abs(a - n) for a, n in zip(arm.state.angles, NEUTRAL, strict=True)) <= 1.0
