"""Shell completion through typer's own mechanism, asked of avoidctl's entry point the way
the bash script of `--show-completion` asks the installed `avoidctl` (the environment it
sets, the program named avoidctl; forked from tests/cli_server.py, and the script itself
run in bash by one test): names come from where the commands look them up (so a profile
in ./personalities is offered), values from the choices."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import AVOIDCTL, DEFAULT_PROFILE, run_cli

BASH = shutil.which("bash")
needs_bash = pytest.mark.skipif(BASH is None, reason="needs bash")


def complete(line: str, cwd: Path | None = None) -> list[str]:
    """What `avoidctl` offers for the last word of ``line`` (a new word after a trailing
    space): the environment bash's completion function sets, as typer defines it."""
    env = {
        "_AVOIDCTL_COMPLETE": "complete_bash",
        "COMP_WORDS": line,
        "COMP_CWORD": str(len(line.split(" ")) - 1),
    }
    result = run_cli(cwd=cwd, environ=env, script=True)
    assert result.returncode == 0, result.stderr
    return result.stdout.split()


def names(listing: str, cwd: Path) -> list[str]:
    shown = run_cli(listing, "list", "--json", cwd=cwd)
    assert shown.returncode == 0, shown.stderr
    return [row["name"] for row in json.loads(shown.stdout)]


@pytest.mark.parametrize(
    "line",
    [
        "avoidctl replay x.csv -p ",
        "avoidctl run --profile ",
        "avoidctl sweep x.csv -r friend -p ",
        "avoidctl motions validate --profile ",
        "avoidctl calibrate curve -p ",
        "avoidctl profiles show ",
        "avoidctl profiles curves ",
    ],
)
def test_profile_names_are_those_profiles_list_gives(line: str, tmp_path: Path) -> None:
    (tmp_path / "personalities").mkdir()
    shutil.copy(DEFAULT_PROFILE, tmp_path / "personalities" / "shy.yaml")
    listed = names("profiles", tmp_path)
    assert {"default", "shy"} <= set(listed)
    assert complete(line, tmp_path) == listed
    assert complete(line + "s", tmp_path) == ["shy"]


def test_compare_profiles_completes_the_name_after_the_last_comma(tmp_path: Path) -> None:
    (tmp_path / "personalities").mkdir()
    shutil.copy(DEFAULT_PROFILE, tmp_path / "personalities" / "shy.yaml")
    assert complete("avoidctl replay x.csv --compare-profiles default,s", tmp_path) == [
        "default,shy"
    ]


@pytest.mark.parametrize("command", ["show", "preview"])
def test_motion_names_are_those_motions_list_gives(command: str, tmp_path: Path) -> None:
    listed = names("motions", tmp_path)
    assert "jitter" in listed
    assert complete(f"avoidctl motions {command} ", tmp_path) == listed
    assert complete(f"avoidctl motions {command} ji", tmp_path) == ["jitter"]


@pytest.mark.parametrize(
    ("line", "offered"),
    [
        ("avoidctl replay x.csv -d h", ["high"]),
        ("avoidctl replay x.csv -d H", ["high"]),
        ("avoidctl run -d ", ["low", "medium", "high"]),
        ("avoidctl replay x.csv -r fr", ["friend"]),
        ("avoidctl sweep x.csv -r ", ["stranger", "acquaintance", "friend", "partner"]),
        ("avoidctl motions preview jitter -r Pa", ["partner"]),
        ("avoidctl calibrate curve -r FR", ["friend"]),
        ("avoidctl calibrate curve -r friend --zone p", ["personal", "public"]),
        ("avoidctl replay x.csv --compare d", ["dominance"]),
        ("avoidctl motions record new --kind ", ["endurance", "avoidance"]),
    ],
)
def test_choices_complete_in_any_case(line: str, offered: list[str]) -> None:
    assert complete(line) == offered


@pytest.mark.parametrize(
    ("line", "offered"),
    [("avoidctl motions preview ji", "jitter"), ("avoidctl replay x.csv -p d", "default")],
)
def test_completing_imports_nothing_heavy(line: str, offered: str) -> None:
    """A tab press starts a process: it lists names without reading a file (no YAML) and
    pays for no device, numpy or figure. (pydantic it does pay for: typer itself imports
    it to convert the values on the line, as for every command but --help.)"""
    code = (
        "import os, sys\n"
        "os.environ.update(_AVOIDCTL_COMPLETE='complete_bash', "
        f"COMP_WORDS={line!r}, COMP_CWORD='{len(line.split()) - 1}')\n"
        "sys.argv = ['avoidctl']\nfrom avoidctl.cli import main\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        "heavy = ('pymycobot', 'numpy', 'matplotlib', 'serial', 'yaml', 'ruamel', 'rich')\n"
        "print(sorted(m for m in heavy if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.split() == [offered, "[]"]


def bash(script: str, home: Path) -> subprocess.CompletedProcess[str]:
    """``script`` run by bash with avoidctl on the PATH; it does more than one thing, so
    bash stays avoidctl's parent and typer detects the shell, as in a user's terminal."""
    env = {**os.environ, "HOME": str(home), "PATH": f"{AVOIDCTL.parent}:{os.environ['PATH']}"}
    return subprocess.run(
        [str(BASH), "-c", script], env=env, capture_output=True, text=True, timeout=60
    )


COMPLETE_DOMINANCE = (
    "COMP_WORDS=(avoidctl replay x.csv -d h); COMP_CWORD=4; "
    '_avoidctl_completion avoidctl; printf "%s\\n" "${COMPREPLY[@]}"'
)


@needs_bash
def test_show_completion_prints_a_script_that_completes_in_bash(tmp_path: Path) -> None:
    shown = bash("avoidctl --show-completion; true", tmp_path)
    assert shown.returncode == 0, shown.stderr
    assert "complete -o default -F _avoidctl_completion avoidctl" in shown.stdout
    result = bash(f'eval "$(avoidctl --show-completion)"; {COMPLETE_DOMINANCE}', tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["high"]


@needs_bash
def test_install_completion_sets_up_bash(tmp_path: Path) -> None:
    installed = bash("avoidctl --install-completion; true", tmp_path)
    assert installed.returncode == 0, installed.stderr
    script = tmp_path / ".bash_completions" / "avoidctl.sh"
    assert f"source '{script}'" in (tmp_path / ".bashrc").read_text(encoding="utf-8")
    result = bash(f"source ~/.bashrc; {COMPLETE_DOMINANCE}", tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["high"]
