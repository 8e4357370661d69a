"""Endurance is visible (issue 14, item 3). The paper: while s_t <= e_th the robot
"displays endurance with increasing intensity", scaled by s_t/e_th. Its two worked
examples of a friend's hand held still, under the real default profile: through the step
as the live loop runs it, and through `avoidctl replay --out` as a user reads it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from avoidctl.records.frame_log import read_frames
from avoidctl.step.model import AVOIDANCE, ENDURANCE
from conftest import DEFAULT_PROFILE, pipeline, run_cli

FRAMES = 40


def step_deviation(cm: float, dominance: str) -> tuple[int, list[int], np.ndarray]:
    """A friend's hand held at ``cm`` from the first frame, through the step: the index of
    the first avoidance, the phases, and each frame's largest joint offset from neutral."""
    pipe = pipeline("friend", dominance)
    _, frames, commands = pipe.advance(pipe.start(), [cm] * FRAMES)
    deviation = np.abs(commands.targets - np.array(pipe.animator.neutral)).max(axis=1)
    return int(np.flatnonzero(frames.fired)[0]), frames.phase.tolist(), deviation


def replay_deviation(tmp_path: Path, cm: float, dominance: str) -> tuple[list[dict], np.ndarray]:
    """The same through `avoidctl replay --out`: the frame log's rows, and each row's
    largest offset from neutral in its target columns."""
    log = tmp_path / f"hand_at_{cm:g}.csv"
    log.write_text("distance_cm\n" + f"{cm}\n" * FRAMES)
    out = tmp_path / "frames.csv"
    result = run_cli(
        "replay",
        str(log),
        "--profile",
        str(DEFAULT_PROFILE),
        "-r",
        "friend",
        "-d",
        dominance,
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    rows = list(read_frames(out))
    neutral = np.array(pipeline("friend", dominance).animator.neutral)
    targets = np.array([[float(r[f"target_j{j}"]) for j in range(1, 7)] for r in rows])
    return rows, np.abs(targets - neutral).max(axis=1)


def test_a_friend_at_10_cm_jitters_visibly_before_the_strike(tmp_path: Path) -> None:
    """High Dominance: the jitter of frames 1 and 2 (s/e_th 0.53, 0.91) moves a joint at
    least 1 deg from neutral before the strike fires at frame 3 (the paper's 0.3 s).
    It was 0.1 deg when the amplitude rose at most 0.1 a frame and faded in over 0.5 s."""
    fired, phases, deviation = step_deviation(10.0, "high")
    assert fired == 2 and phases[:2] == [ENDURANCE] * 2 and phases[2] == AVOIDANCE
    assert deviation[:fired].max() >= 1.0

    rows, logged = replay_deviation(tmp_path, 10.0, "high")
    first = next(i for i, r in enumerate(rows) if r["event"] == "avoid")
    assert rows[first]["frame"] == "3" and rows[first]["motion"] == "strike"
    assert {r["motion"] for r in rows[:first]} == {"jitter"}
    assert logged[:first].max() >= 1.0
    assert logged.tolist() == deviation.tolist()  # replay writes what the step sent


def test_a_friend_at_30_cm_breathes_several_degrees_deep_by_frame_6(tmp_path: Path) -> None:
    """Medium Dominance: frames 1..6 are endurance (s/e_th 0.33 .. 0.98), and by frame 6
    the deep breathing has moved a joint several (at least 3) degrees from neutral,
    deeper frame by frame, before the push away at frame 7. It was 1.8 deg."""
    fired, phases, deviation = step_deviation(30.0, "medium")
    assert fired == 6 and phases[:6] == [ENDURANCE] * 6
    assert deviation[5] >= 3.0
    assert np.all(np.diff(deviation[:6]) > 0)

    rows, logged = replay_deviation(tmp_path, 30.0, "medium")
    assert [r["motion"] for r in rows[:6]] == ["deep_breathing"] * 6
    assert rows[6]["event"] == "avoid" and rows[6]["motion"] == "push_away"
    assert logged[5] >= 3.0 and logged.tolist() == deviation.tolist()
