"""Helpers for end-to-end runs: `avoidctl run` as a real process against virtual devices."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import time
from pathlib import Path

import cli_server

from avoidctl.devices.atom import RELEASE_ALL
from avoidctl.devices.virtual.mycobot import VirtualMyCobot

NEUTRAL = [0.0, -10.0, -50.0, -30.0, 0.0, 0.0]
LIMITS = [(-160, 160), (-130, 130), (-140, 140), (-140, 140), (-145, 150), (-170, 170)]
MAX_STEP = 8.0


def hand_at(distance: float, seconds: float = 60) -> list[float | None]:
    return [400.0] * 5 + [distance] * int(seconds * 10)


def start(
    argv: list[str], cwd: Path, fresh: bool = False
) -> subprocess.Popen[str] | cli_server.Forked:
    """``python -m avoidctl ARGV`` started and left running, its output on pipes, its
    configuration folder under ``cwd``: forked from the pre-imported server, or a fresh
    interpreter (``fresh``, for a test of what other programs see of the process, such
    as its command line; or AVOIDCTL_TEST_FRESH=1, as for ``run_cli``)."""
    if not fresh and os.environ.get("AVOIDCTL_TEST_FRESH") != "1":
        return cli_server.spawn(argv, cwd, _env(cwd))
    return start_fresh(argv, cwd)


def start_fresh(
    argv: list[str], cwd: Path, stdin: int = subprocess.DEVNULL
) -> subprocess.Popen[str]:
    """``python -m avoidctl ARGV`` in a fresh interpreter, its output on pipes (and its
    input, with ``stdin=subprocess.PIPE``: a command to talk to), its configuration folder
    under ``cwd``."""
    return subprocess.Popen(
        [sys.executable, "-m", "avoidctl", *argv],
        cwd=cwd,
        env=_env(cwd),
        stdin=stdin,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _env(cwd: Path) -> dict[str, str]:
    return {**os.environ, "AVOIDCTL_CONFIG_DIR": str(cwd / "config")}


def start_run(
    sensor: str, arm: str, log: Path, *args: str, live: bool = False, fresh: bool = False
) -> subprocess.Popen[str] | cli_server.Forked:
    command = ["run", "--sensor", sensor, "--arm", arm, *([] if live else ["--no-live"])]
    command += ["--log", str(log), "-r", "friend", "-d", "high", *args]
    return start(command, log.parent, fresh)


def start_study_run(
    study: Path, participant: str, sensor: str, *args: str
) -> subprocess.Popen[str] | cli_server.Forked:
    """`avoidctl study run` of one participant, unattended, with no arm."""
    command = ["study", "run", str(study), "-P", participant, "--sensor", sensor]
    return start([*command, "--arm", "none", "--no-live", "--yes", *args], study.parent)


def run_simulated_participants(study: Path, participants: str, spec: str) -> None:
    """`avoidctl study run --participants FIRST-LAST --sim --yes --sim-participant SPEC`,
    to its end (several trials: longer than run_cli waits)."""
    command = ["study", "run", str(study), "--participants", participants, "--sim", "--yes"]
    proc = start([*command, "--no-live", "--sim-participant", spec], study.parent)
    code, _out, err = finish(proc, timeout_s=300)
    assert code == 0, err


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


def finish(
    proc: subprocess.Popen[str] | cli_server.Forked, timeout_s: float = 30
) -> tuple[int, str, str]:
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
