"""Every command that reads a file refuses what is not one: `/dev/zero` (directly or by a
symlink), a FIFO, as any input of any command (a log, a table, a table's log, a
calibration, a sidecar, a scenario, a study file, a person's record, a profile), exits 2
at once naming the file, and reads none of it (a read of /dev/zero never ends; a FIFO
never opens). Each command runs as a real process with a time limit: one that read on
would be stopped and fail."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from conftest import REPO, run_cli

EXAMPLE = REPO / "examples" / "friend_hand_stays.csv"
ZERO = "z.csv"  # symlinks to /dev/zero in each test's folder
ZERO_YAML = "z.yaml"


def folder_with_traps(tmp_path: Path) -> Path:
    """A folder with a symlink to /dev/zero, a FIFO, a good log, and files whose own
    inputs are /dev/zero: a trials table, a study, a log's sidecar, a person's record."""
    (tmp_path / ZERO).symlink_to("/dev/zero")
    (tmp_path / ZERO_YAML).symlink_to("/dev/zero")
    os.mkfifo(tmp_path / "fifo.csv")
    shutil.copy(EXAMPLE, tmp_path / "walk.csv")
    shutil.copy(EXAMPLE, tmp_path / "run.csv")
    (tmp_path / "run.json").symlink_to("/dev/zero")  # as earlier runs named it
    shutil.copy(EXAMPLE, tmp_path / "new.csv")
    (tmp_path / "new.run.json").symlink_to("/dev/zero")
    (tmp_path / "trials.csv").write_text(f"log,observed_avoid_s\n{ZERO},1.0\n")
    (tmp_path / "study").mkdir()
    (tmp_path / "study" / "study.yaml").symlink_to("/dev/zero")
    people = tmp_path / "people"  # AVOIDCTL_DATA_DIR is the test's folder
    people.mkdir()
    (people / "P11.json").symlink_to("/dev/zero")
    return tmp_path


COMMANDS = {
    "replay a log": (["replay", ZERO], ZERO),
    "replay a FIFO": (["replay", "fifo.csv"], "fifo.csv"),
    "replay's calibration": (["replay", "walk.csv", "--calibration", ZERO], ZERO),
    "a log's sidecar": (["replay", "new.csv"], "new.run.json"),
    "a log's sidecar of old": (["replay", "run.csv"], "run.json"),
    "replay's profile": (["replay", "walk.csv", "-p", ZERO_YAML], ZERO_YAML),
    "sweep": (["sweep", ZERO, "-r", "friend", "--param", "decay=0.5,0.6"], ZERO),
    "export": (["export", ZERO, "--format", "csv", "--out", "out.csv"], ZERO),
    "fit's table": (["fit", ZERO, "--params", "tolerance"], ZERO),
    "a table's log": (["fit", "trials.csv", "--params", "tolerance"], ZERO),
    "calibration pairs": (["calibrate", "sensor", "--from-csv", ZERO, "--out", "c.json"], ZERO),
    "IR pairs": (["calibrate", "sensor", "--ir", "--from-csv", ZERO], ZERO),
    "a scenario": (["sim", "arduino", "--scenario", ZERO], ZERO),
    "a study file": (["study", "validate", "study"], "study.yaml"),
    "a person's record": (["people", "show", "P11"], "P11.json"),
    "a profile": (["profiles", "validate", ZERO_YAML], ZERO_YAML),
    "a motion": (["motions", "validate", ZERO_YAML], ZERO_YAML),
}


@pytest.mark.parametrize("name", COMMANDS)
def test_what_is_not_a_file_is_refused_unread(
    tmp_path: Path, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    here = folder_with_traps(tmp_path)
    monkeypatch.setenv("AVOIDCTL_DATA_DIR", str(here))
    args, culprit = COMMANDS[name]
    done = run_cli(*args, cwd=here)
    assert done.returncode == 2, done.stderr
    what = "a FIFO (named pipe)" if culprit == "fifo.csv" else "a device"
    assert f"{culprit}: is {what}, not a regular file" in done.stderr
    assert "Traceback" not in done.stderr


CSV_COMMANDS = {
    "replay a log": ["replay", "long.csv"],
    "sweep": ["sweep", "long.csv", "-r", "friend", "--param", "decay=0.5,0.6"],
    "export": ["export", "long.csv", "--format", "csv", "--out", "out.csv"],
    "fit's table": ["fit", "long.csv", "--params", "tolerance"],
    "calibration pairs": ["calibrate", "sensor", "--from-csv", "long.csv", "--out", "c.json"],
}


@pytest.mark.parametrize("name", CSV_COMMANDS)
def test_a_line_past_the_cap_is_refused_by_its_number(tmp_path: Path, name: str) -> None:
    """A 3 MiB row of commas (3M cells for the csv module) after two good rows: exit 2
    naming line 4, before any reader holds it."""
    lines = EXAMPLE.read_text(encoding="utf-8").splitlines(keepends=True)[:3]
    (tmp_path / "long.csv").write_text("".join(lines) + "," * (3 << 20) + "\n")
    done = run_cli(*CSV_COMMANDS[name], cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "long.csv:4: the line is over 1,048,576 bytes" in done.stderr
    assert not (tmp_path / "out.csv").exists() and not (tmp_path / "c.json").exists()
