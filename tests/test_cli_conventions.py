"""Conventions users of typer/rich tools expect (issue 13's list, as far as it goes)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLES, run_cli

EXAMPLE = EXAMPLES / "friend_hand_stays.csv"


@pytest.mark.parametrize("command", [[], ["replay"], ["profiles", "list"], ["calibrate", "sensor"]])
def test_dash_h_is_help(command: list[str]) -> None:
    short, long = run_cli(*command, "-h"), run_cli(*command, "--help")
    assert short.returncode == 0 and short.stdout == long.stdout
    assert short.stdout.startswith("Usage:")


def test_a_log_into_a_missing_folder_is_refused_as_out_is(tmp_path: Path) -> None:
    """--log, like --out, does not make up folders: a typo in a study's path is an error
    (it used to create /nonexistent/...); only the default runs/ is made on first use."""
    missing = tmp_path / "no" / "such" / "run.csv"
    result = run_cli("run", "--sim", "--duration", "1", "--log", str(missing), cwd=tmp_path)
    assert result.returncode == 2
    assert f"the folder {missing.parent} does not exist" in result.stderr
    assert not (tmp_path / "no").exists()
    result = run_cli("run", "--sim", "--duration", "1", "--no-live", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert len(list((tmp_path / "runs").glob("*.csv"))) == 1


def test_choices_take_any_case_and_a_typo_gets_a_suggestion() -> None:
    log = str(EXAMPLE)
    result = run_cli("replay", log, "-r", "Friend", "-d", "HIGH", "--json")
    assert result.returncode == 0, result.stderr
    assert '"relationship": "friend", "dominance": "high"' in result.stdout
    result = run_cli("replay", log, "-r", "frend")
    assert result.returncode == 2
    assert "'frend' is not one of stranger, acquaintance, friend, partner" in result.stderr
    assert "did you mean 'friend'?" in result.stderr and "Value error" not in result.stderr
    assert "did you mean 'dominance'?" in run_cli("replay", log, "--compare", "dominanc").stderr


def test_options_that_do_not_go_together_say_so() -> None:
    result = run_cli("replay", str(EXAMPLE), "--compare", "relationship", "--compare-profiles", "x")
    assert result.returncode == 2
    assert "--compare and --compare-profiles do not go together" in result.stderr


@pytest.mark.parametrize("group", [[], ["profiles"], ["motions"], ["sim"], ["calibrate"]])
def test_command_summaries_are_never_cut(group: list[str]) -> None:
    """On an 80-column terminal every command's one-line summary is whole."""
    env = {**os.environ, "COLUMNS": "80"}
    result = subprocess.run(
        [sys.executable, "-m", "avoidctl", *group, "--help"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    listed = result.stdout.split("Commands:")[1].strip().splitlines()
    assert listed and all(not line.rstrip().endswith("...") for line in listed), listed
    assert all(line.rstrip().endswith(".") for line in listed), listed


def test_a_tab_in_yaml_says_to_use_spaces(tmp_path: Path) -> None:
    profile = tmp_path / "tabs.yaml"
    profile.write_text("name: tabs\n\tdecay: 0.7\n", encoding="utf-8")
    result = run_cli("profiles", "validate", str(profile))
    assert result.returncode == 2
    assert f"{profile}:2: YAML: tabs are not allowed for indentation; use spaces" in result.stderr


def test_a_mistyped_profile_or_motion_name_gets_a_suggestion() -> None:
    result = run_cli("replay", str(EXAMPLE), "-p", "defualt")
    assert result.returncode == 2 and "did you mean 'default'?" in result.stderr
    result = run_cli("motions", "show", "jiter")
    assert result.returncode == 2 and "did you mean 'jitter'?" in result.stderr


@pytest.mark.parametrize(
    ("setting", "meant"),
    [
        ("friend.tolerence=0.9", "tolerance"),
        ("deacy=0.5", "decay"),
        ("safety.max_stp_deg=3", "max_step_deg"),
        ("friend.anchors=[{distanse_cm: 1, n: 1}, {distance_cm: 2, n: 0.5}]", "distance_cm"),
    ],
)
def test_a_mistyped_set_key_gets_a_suggestion(setting: str, meant: str) -> None:
    result = run_cli("replay", str(EXAMPLE), "--set", setting)
    assert result.returncode == 2
    assert f"unknown key (did you mean {meant!r}?)" in result.stderr
