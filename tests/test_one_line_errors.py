"""A user's mistake is one line and exit 2, never a traceback or a numpy warning, and a
boolean is never taken for a number (YAML reads yes, no, on, off as booleans)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from avoidctl.config.study import Item
from conftest import DEFAULT_PROFILE, EXAMPLES, run_cli

LOG = str(EXAMPLES / "friend_hand_stays.csv")


def _one_line(result: subprocess.CompletedProcess[str], *words: str) -> None:
    assert result.returncode == 2, result.stderr
    for word in words:
        assert word in result.stderr, result.stderr
    assert "Traceback" not in result.stderr and "Warning" not in result.stderr


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("updated_at", "2026-01-01T00:00:00", "has no time zone"),
        ("strain", int("9" * 400), "strain: expected a finite number >= 0"),
        ("strain", True, "strain: expected a number, got true"),
        ("runs", 1.5, "runs: expected a whole count"),
    ],
    ids=["no-zone", "400-digits", "bool", "runs"],
)
def test_a_damaged_people_record_is_named(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, field: str, value: object, words: str
) -> None:
    monkeypatch.setenv("AVOIDCTL_DATA_DIR", str(tmp_path / "data"))
    folder = tmp_path / "data" / "people"
    folder.mkdir(parents=True)
    record = {
        "id": "P11",
        "strain": 1.0,
        "updated_at": "2026-01-01T00:00:00+00:00",
        "half_life_s": 60.0,
        "runs": 1,
    }
    (folder / "P11.json").write_text(json.dumps({**record, field: value}))
    for command in (["people", "list"], ["people", "show", "P11"]):
        _one_line(run_cli(*command, cwd=tmp_path), "P11.json", words, "people forget P11")


@pytest.mark.parametrize("answer", [math.nan, math.inf, -math.inf])
def test_an_answer_that_is_no_finite_number_is_refused(answer: float) -> None:
    likert = Item(id="calm", text="How calm was it?")
    number = Item(id="cm", text="How close?", kind="number", min=0, max=100)
    for item in (likert, number):
        assert item.check(answer) == f"expected a finite number, got {answer}"
    assert likert.check(3) is None and number.check(30.5) is None


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("study")
    assert run_cli("study", "new", "pilot", cwd=folder).returncode == 0
    return folder


@pytest.mark.parametrize(
    ("participant", "words"),
    [("P" * 301, "use 1-64 letters"), ("P" + "1" * 5000, "use 1-64 letters")],
    ids=["301-characters", "5000-digits"],
)
def test_a_participant_code_too_long_is_refused(study: Path, participant: str, words: str) -> None:
    result = run_cli("study", "run", "pilot", "-P", participant, "--sim", "--yes", cwd=study)
    _one_line(result, "--participant", words)
    assert len(result.stderr) < 400  # the code is cut, not echoed whole


def test_participant_ranges_are_bounded(study: Path) -> None:
    huge = run_cli("study", "run", "pilot", "--participants", "P1-P999999999", "--sim", cwd=study)
    _one_line(huge, "at most 1000 in one go")
    digits = run_cli("study", "run", "pilot", "--participants", "P1-P" + "9" * 5000, cwd=study)
    _one_line(digits, "expected FIRST-LAST")


def test_fit_without_its_extra_says_which_to_install(tmp_path: Path) -> None:
    hide = "import sys; sys.modules['scipy'] = None; from avoidctl.cli import main; main()"
    args = ["fit", str(tmp_path / "trials.csv"), "--params", "tolerance"]
    result = subprocess.run(
        [sys.executable, "-c", hide, *args], capture_output=True, text=True, timeout=60
    )
    _one_line(result, "avoidctl fit needs the scipy package: pip install 'avoidctl[fit]'")


def test_numbers_that_would_warn_are_refused_or_computed_quietly(tmp_path: Path) -> None:
    tiny = run_cli("replay", LOG, "-r", "friend", "--set", "friend.tolerance=1e-320")
    _one_line(tiny, "relationships.friend.tolerance", "greater than or equal to 0.000000001")
    huge = tmp_path / "huge.json"
    huge.write_text(json.dumps({"scale": 1e308, "offset_cm": 0.0}))
    forced = run_cli("replay", LOG, "--calibration", str(huge), "--force-calibration", "--json")
    assert forced.returncode == 0 and "RuntimeWarning" not in forced.stderr
    assert json.loads(forced.stdout)["max_s"] == 0  # every reading beyond the clamp: nobody


@pytest.mark.parametrize(
    "setting",
    [
        "friend.tolerance=true",
        "decay=off",
        "median_window=yes",
        "robot.neutral_deg=[false,0,0,0,0,0]",
        "sensor.lost_after_s=on",
    ],
)
def test_a_boolean_is_no_number(setting: str) -> None:
    _one_line(run_cli("replay", LOG, "--set", setting), "expected a number, not a boolean")


def test_a_boolean_is_no_number_in_a_profile_file_either(tmp_path: Path) -> None:
    text = DEFAULT_PROFILE.read_text().replace("decay: 0.7 ", "decay: yes ")
    assert "decay: yes" in text
    profile = tmp_path / "yes.yaml"
    profile.write_text(text)
    line = text.splitlines().index(next(x for x in text.splitlines() if "decay: yes" in x)) + 1
    _one_line(run_cli("profiles", "validate", str(profile)), f"yes.yaml:{line}: decay: expected")
    # a switch is still one
    assert run_cli("replay", LOG, "--set", "expression.enabled=yes", "--json").returncode == 0


def test_one_key_swept_under_two_spellings_is_refused() -> None:
    twice = ["--param", "friend.tolerance=0.5,0.7", "--param", "relationships.friend.tolerance=0.9"]
    result = run_cli("sweep", LOG, "-r", "friend", *twice)
    _one_line(result, "'friend.tolerance' and 'relationships.friend.tolerance' are one key")


@pytest.mark.parametrize(
    ("header", "words"),
    [
        ("distance_cm," + "x" * 70_000, "the header line is over 65,536 characters"),
        (
            ",".join(f"c{i}" for i in range(5000)) + ",distance_cm",
            "the header names 5,001 columns; at most 4,096",
        ),
    ],
    ids=["long", "wide"],
)
def test_a_header_too_long_or_too_wide_is_refused_before_it_is_read(
    tmp_path: Path, header: str, words: str
) -> None:
    table = tmp_path / "big.csv"
    table.write_text(header + "\n1,2\n")
    for command in (
        ["replay", str(table)],
        ["fit", str(table), "--params", "tolerance"],
        ["calibrate", "sensor", "--from-csv", str(table), "--out", str(tmp_path / "cal.json")],
    ):
        _one_line(run_cli(*command, cwd=tmp_path), f"big.csv:1: {words}")
