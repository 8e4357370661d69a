"""No path around the envelope: the first step from an arm found outside the limits, every
motion that heads toward the person, and every step after, stay bounded."""

from __future__ import annotations

import itertools
import json
import re
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avoidctl.config.pipeline import Pipeline, load
from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.step.envelope import Envelope
from avoidctl.step.model import ENDURANCE
from avoidctl.step.names import Dominance
from conftest import DEFAULT_PROFILE, REPO
from harness import MAX_STEP, NEUTRAL, assert_arm_safe, finish, hand_at, rows, start_run, wait_rows

LIMITS_50 = ((-50.0, 50.0),) * 6


def test_an_arm_outside_the_limits_comes_inside_a_step_at_a_time() -> None:
    """J1 at 120 deg with limits +-50: the first target is 112, not a 70 deg jump to 50."""
    envelope = Envelope(LIMITS_50, max_speed=80, approach_max_speed=50, max_step=8.0)
    previous = (120.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert envelope.outside(previous) == ["J1 120 deg (limits -50..50)"]
    path = []
    for _ in range(30):
        command = envelope.enforce((0.0,) * 6, previous, 20, False)
        path.append(command.target[0])
        previous = command.target
    assert path[:3] == [112.0, 104.0, 96.0]
    assert path[14:] == [0.0] * 16  # 120 = 15 x 8: inside and at neutral on the 15th frame
    assert [a - b for a, b in itertools.pairwise(path[:15])] == [8.0] * 14
    assert envelope.outside(previous) == []


def distance_outside(x: float, lo: float, hi: float) -> float:
    return max(lo - x, x - hi, 0.0)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-170, -1), min_size=6, max_size=6),
    st.lists(st.floats(1, 170), min_size=6, max_size=6),
    st.lists(st.floats(-300, 300), min_size=6, max_size=6),
    st.lists(st.lists(st.floats(-400, 400), min_size=6, max_size=6), min_size=1, max_size=40),
    st.floats(0.5, 20),
)
def test_no_step_is_ever_larger_than_max_step(
    los: list[float],
    his: list[float],
    start: list[float],
    wanted: list[list[float]],
    step: float,
) -> None:
    """From anywhere, inside the limits or not, toward any targets: every joint moves at
    most max_step a frame; one outside the limits heads inside at the full step; one
    inside stays inside."""
    limits = tuple(zip(los, his, strict=True))
    envelope = Envelope(limits, max_speed=80, approach_max_speed=50, max_step=step)
    sent = envelope.enforce_all(
        np.array(wanted), tuple(start), np.full(len(wanted), 20.0), np.zeros(len(wanted), bool)
    )
    previous = start
    for row in sent.targets.tolist():
        for x, p, (lo, hi) in zip(row, previous, limits, strict=True):
            assert abs(x - p) <= step + 1e-9
            before, after = distance_outside(p, lo, hi), distance_outside(x, lo, hi)
            assert after <= max(before - step, 0.0) + 1e-9
        previous = row


def test_an_endurance_motion_that_approaches_the_person_is_capped(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """approaches_person caps every motion that has it: a jitter marked so streams at the
    strike cap (50), not at its own speed_pct (60)."""
    folder = tmp_path / "motions"
    folder.mkdir()
    jitter = (REPO / "motions" / "jitter.yaml").read_text(encoding="utf-8")
    (folder / "jitter.yaml").write_text(
        jitter.replace("loop: true", "loop: true\napproaches_person: true"), encoding="utf-8"
    )
    monkeypatch.chdir(tmp_path)
    pipe = Pipeline.build(load(str(DEFAULT_PROFILE)), dominance=Dominance.high)
    assert pipe.animator.endurance.approaches_person
    _, frames, commands = pipe.advance(pipe.start(), [400.0] * 5 + [60.0] * 40)
    enduring = frames.phase == ENDURANCE
    assert enduring.any()
    assert set(commands.speeds[enduring].tolist()) == {50}


def test_a_reload_mid_avoidance_waits_for_it_and_never_jumps(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    """Mid push-away (J1 sweeping to -42), the profile is edited so that the arm's target
    lies outside the new limits (J1 >= -20, neutral J1 30). The reload waits for the
    avoidance to end, and the arm gets there in steps of max_step_deg at most."""
    profile = tmp_path / "mine.yaml"
    text = DEFAULT_PROFILE.read_text(encoding="utf-8")
    profile.write_text(text, encoding="utf-8")
    moved = text.replace(
        "neutral_deg: [0, -10, -50, -30, 0, 0]", "neutral_deg: [30, -10, -50, -30, 0, 0]"
    )
    moved = moved.replace("    - [-160, 160]\n", "    - [-20, 160]\n", 1)
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(10.0)) as sensor:
        proc = start_run(
            sensor.path,
            arm.path,
            log,
            "--profile",
            str(profile),
            "-d",
            "medium",
            "--duration",
            "12",
        )
        deadline = time.monotonic() + 20
        while not any(r["phase"] == "avoidance" and float(r["target_j1"]) < -25 for r in rows(log)):
            assert time.monotonic() < deadline, "no push-away past J1 -25"
            time.sleep(0.02)
        profile.write_text(moved, encoding="utf-8")
        code, out, err = finish(proc)
    assert code == 0, err
    assert "profile edit read; it takes effect when this avoidance ends" in out
    reloaded = re.search(r"profile reloaded from .* at frame (\d+)", out)
    assert reloaded, out
    at = int(reloaded.group(1))
    frames = rows(log)
    # the avoidance under way played out first: the swap came at its end
    edited = next(i for i, r in enumerate(frames) if float(r["target_j1"]) < -25)
    assert all(r["phase"] == "avoidance" for r in frames[edited:at])
    assert frames[at]["phase"] != "avoidance" or frames[at]["event"] == "avoid"
    previous = NEUTRAL
    for angles, _speed in arm.sent_targets():
        assert max(abs(a - b) for a, b in zip(angles, previous, strict=True)) <= MAX_STEP + 0.011
        previous = angles
    assert all(float(r["target_j1"]) >= -20 for r in frames[at + 10 :])
    assert arm.sent_targets()[-1][0][0] == 30.0  # at the new neutral at the end


def test_an_oversized_profile_edit_is_refused_unread(tmp_path: Path, arm: VirtualMyCobot) -> None:
    """A 2 MB profile written mid-run is refused (over 1 MiB) and the run goes on as it
    was."""
    profile = tmp_path / "mine.yaml"
    text = DEFAULT_PROFILE.read_text(encoding="utf-8")
    profile.write_text(text, encoding="utf-8")
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(300.0)) as sensor:
        proc = start_run(sensor.path, arm.path, log, "--profile", str(profile), "--duration", "4")
        wait_rows(log, 10)
        profile.write_text(text + "# " + "x" * 2_000_000 + "\n", encoding="utf-8")
        code, out, err = finish(proc)
    assert code == 0, err
    assert "profile edit rejected" in out and "at most 1,048,576" in out
    assert "profile reloaded" not in out
    assert_arm_safe(arm)


def test_a_run_starting_outside_the_limits_says_so_and_steps_inside(tmp_path: Path) -> None:
    """The arm is at J1 120 deg; the profile allows J1 +-50. The run says so, and brings
    it inside at max_step_deg a frame and the neutral speed (before: J1=50 at speed 80)."""
    profile = tmp_path / "narrow.yaml"
    text = DEFAULT_PROFILE.read_text(encoding="utf-8")
    profile.write_text(text.replace("    - [-160, 160]\n", "    - [-50, 50]\n", 1), "utf-8")
    log = tmp_path / "run.csv"
    start = [120.0, *NEUTRAL[1:]]
    with VirtualArduino(hand_at(300.0)) as sensor, VirtualMyCobot(angles=start) as arm:
        proc = start_run(sensor.path, arm.path, log, "--profile", str(profile), "--duration", "2")
        code, out, err = finish(proc)
        sent = arm.sent_targets()
    assert code == 0, err
    assert "outside the profile's limits: J1 120 deg (limits -50..50)" in out
    assert [angles[0] for angles, _ in sent[:3]] == [112.0, 104.0, 96.0]
    assert {speed for _, speed in sent[:15]} == {20}  # the profile's neutral_speed_pct
    previous = start
    for angles, _speed in sent:
        assert max(abs(a - b) for a, b in zip(angles, previous, strict=True)) <= MAX_STEP + 0.011
        previous = angles
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["start_outside_limits"] == ["J1 120 deg (limits -50..50)"]
