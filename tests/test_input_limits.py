"""Every input has a size limit: a YAML file that is not a regular file or is over 1 MiB
is refused before it is read, and a motion cannot be absurdly long or many-keyframed
(each exit 2 with the file, line and field)."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import REPO, run_cli

JITTER = (REPO / "motions" / "jitter.yaml").read_text(encoding="utf-8")


@pytest.mark.parametrize("command", [["profiles", "validate"], ["motions", "validate"]])
def test_a_special_file_is_refused_unread(command: list[str]) -> None:
    result = run_cli(*command, "/dev/zero")
    assert result.returncode == 2
    assert "/dev/zero: is not a regular file" in result.stderr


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
