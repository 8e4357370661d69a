"""Every input has a limit: a YAML file that is not a regular file or is over 1 MiB is
refused before it is read, a motion cannot be absurdly long or many-keyframed, and no
accepted number can overflow the frames (each exit 2 with the file, line and field)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from conftest import REPO, run_cli

JITTER = (REPO / "motions" / "jitter.yaml").read_text(encoding="utf-8")
EXAMPLE = REPO / "examples" / "friend_hand_stays.csv"


@pytest.mark.parametrize("command", [["profiles", "validate"], ["motions", "validate"]])
def test_a_special_file_is_refused_unread(command: list[str]) -> None:
    result = run_cli(*command, "/dev/zero")
    assert result.returncode == 2
    assert "/dev/zero: is a device, not a regular file" in result.stderr


def test_a_folder_and_a_file_over_a_mebibyte_are_refused(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    big.write_text("name: big\n# " + "x" * (1 << 20) + "\n", encoding="utf-8")
    result = run_cli("profiles", "validate", str(big), str(tmp_path))
    assert result.returncode == 2
    assert f"{big}: is 1,048,589 bytes; a YAML file here is at most 1,048,576" in result.stderr
    assert f"{tmp_path}: is a folder" in result.stderr
    result = run_cli("replay", str(REPO / "examples" / "friend_hand_stays.csv"), "-p", str(big))
    assert result.returncode == 2 and "at most 1,048,576" in result.stderr


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("{t: 0.8,", "{t: 1e7,"), "keyframes.8.t: Input should be less than or equal to 60"),
        (("{t: 0.8,", "{t: .inf,"), "keyframes.8.t"),
    ],
)
def test_a_motion_longer_than_a_minute_is_refused(
    tmp_path: Path, edit: tuple[str, str], message: str
) -> None:
    motion = tmp_path / "far.yaml"
    motion.write_text(JITTER.replace(*edit), encoding="utf-8")
    result = run_cli("motions", "validate", str(motion))
    assert result.returncode == 2
    assert f"{motion}:22: {message}" in result.stderr


def test_a_motion_with_too_many_keyframes_is_refused(tmp_path: Path) -> None:
    head = JITTER[: JITTER.index("keyframes:")]
    rows = "".join(f"  - {{t: {i * 0.01:.2f}, joints: [0, 0, 0, 0, 0, 0]}}\n" for i in range(1200))
    motion = tmp_path / "many.yaml"
    motion.write_text(head + "keyframes:\n" + rows, encoding="utf-8")
    result = run_cli("motions", "validate", str(motion))
    assert result.returncode == 2
    assert "keyframes: List should have at most 1000 items" in result.stderr


@pytest.mark.parametrize(
    "setting",
    [
        "friend.speed_gain=1e308",
        "friend.amplitude_gain=11",
        "friend.a=1e308",
        "friend.tolerance=1e307",
        "friend.max_dislike=1e308",
        "missing_reading.hold_s=1e308",
        "friend.anchors=[{distance_cm: 900, n: 1}, {distance_cm: 1000, n: 0.0001}]",
    ],
)
def test_numbers_that_would_overflow_are_refused(setting: str) -> None:
    """Each of these crashed with OverflowError or drove s to infinity (Infinity in
    --json, null in the frame log); now they are refused like any bad value."""
    result = run_cli("replay", str(EXAMPLE), "-r", "friend", "--set", setting, "--json")
    assert result.returncode == 2, result.stdout
    assert f"--set {setting}: relationships.friend" in result.stderr or "hold_s" in result.stderr
    assert "Traceback" not in result.stderr


def test_the_largest_numbers_accepted_give_finite_frames(tmp_path: Path) -> None:
    """At every bound at once (a = 1e6, c just below 1, gains 10) a hand at 0 cm for a
    long while: every frame is finite, and --json is valid JSON."""
    log = tmp_path / "touch.csv"
    log.write_text("distance_cm\n" + "0\n" * 5000, encoding="utf-8")
    out = tmp_path / "frames.csv"
    sets = ["friend.a=1000000", "friend.b=-0.0001", "friend.tolerance=999999"]
    sets += ["friend.max_dislike=1000000", "decay=0.9999999999999999"]
    sets += ["friend.speed_gain=10", "friend.amplitude_gain=1"]
    args = [arg for s in sets for arg in ("--set", s)]
    result = run_cli("replay", str(log), "-r", "friend", *args, "--json", "--out", str(out))
    assert result.returncode == 0, result.stderr

    def refuse(constant: str) -> None:
        raise AssertionError(f"--json printed {constant}")

    summary = json.loads(result.stdout, parse_constant=refuse)
    assert math.isfinite(summary["max_s"]) and summary["max_s"] > 1e9
    with out.open(newline="") as handle:
        for row in csv.DictReader(handle):
            assert all(math.isfinite(float(row[c])) for c in ("n", "s", "intensity", "speed"))
