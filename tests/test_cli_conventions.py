"""Conventions users of typer/rich tools expect (issue 13's list, as far as it goes)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.core import TyperGroup
from typer.main import get_command

from avoidctl.cli.app import ENTRIES, app, listing
from conftest import EXAMPLES, run_cli

EXAMPLE = EXAMPLES / "friend_hand_stays.csv"


def command_paths(group: TyperGroup, above: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """Every command and group under ``group``, as the words that name it."""
    paths = [above]
    for name, command in group.commands.items():
        if isinstance(command, TyperGroup):
            paths += command_paths(command, (*above, name))
        else:
            paths.append((*above, name))
    return paths


ROOT = get_command(app)
assert isinstance(ROOT, TyperGroup)
EVERY_COMMAND = command_paths(ROOT)

# what typer shows of a parameter's Python type: <str>, <float range>, <list[Path]>, ...
PYTHON_TYPE = re.compile(
    r"[<>\[\]]|\brange\b|\b(?:str|int|float|bool|Path|list|tuple|dict|datetime|None)\b"
)


def help_terms(command: tuple[str, ...]) -> list[str]:
    """The left column of the Arguments and Options sections: each name with its metavar."""
    shown = run_cli(*command, "--help")
    assert shown.returncode == 0, shown.stderr
    terms, listing = [], False
    for line in shown.stdout.splitlines():
        if line in ("Arguments:", "Options:"):
            listing = True
        elif not line.startswith(" "):
            listing = False
        elif listing and not line.startswith("   "):
            terms.append(re.split(r"\s{2,}", line.strip())[0])
    return terms


def test_the_roots_own_help_is_the_whole_apps() -> None:
    """`avoidctl --help` is made from the commands' names and one-line helps, not from
    the commands: it reads as the whole app's help does, word for word."""
    quick = listing()
    shown = [
        root.get_help(root.make_context("avoidctl", [], resilient_parsing=True))
        for root in (quick, ROOT)
    ]
    assert shown[0] == shown[1]
    assert list(quick.commands) == list(ROOT.commands) == [entry.name for entry in ENTRIES]


def modules_after(*argv: str) -> set[str]:
    """The avoidctl.cli modules a fresh interpreter has imported once ``avoidctl ARGV``
    has run (its own process: the test server has every command imported)."""
    code = (
        f"import sys\nsys.argv = ['avoidctl', *{list(argv)!r}]\nfrom avoidctl.cli import main\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        "print(*sorted(m for m in sys.modules if m.startswith('avoidctl.cli.')))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    return set(done.stdout.splitlines()[-1].split())


def test_a_command_line_imports_only_the_command_it_runs() -> None:
    """typer makes every parameter of every command it is given before it parses: a
    command line is given the command it names alone, and the root's help none."""
    commands = {entry.module for entry in ENTRIES}
    assert not modules_after("--help") & commands
    assert modules_after("replay", "--help") & commands == {"avoidctl.cli.replay"}
    assert modules_after("profiles", "list") & commands == {"avoidctl.cli.profiles"}
    assert modules_after("rpelay") >= commands  # the whole app, to say what it might be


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
        ("freind.tolerance=0.9", "friend"),  # a relationship's name, the keys' shorthand
        ("aquaintance.b=-0.01", "acquaintance"),
        ("expresion.enabled=true", "expression"),
    ],
)
def test_a_mistyped_set_key_gets_a_suggestion(setting: str, meant: str) -> None:
    result = run_cli("replay", str(EXAMPLE), "--set", setting)
    assert result.returncode == 2
    assert f"unknown key (did you mean {meant!r}?)" in result.stderr


@pytest.mark.parametrize("command", EVERY_COMMAND, ids=" ".join)
def test_no_help_shows_a_python_type(command: tuple[str, ...]) -> None:
    """Metavars are words (NAME|PATH, PORT, N, PATH, a|b|c), never `<str>` or `<list[Path]>`."""
    terms = help_terms(command)
    assert "-h, --help" in terms
    assert [term for term in terms if PYTHON_TYPE.search(term)] == []


RELATIONSHIPS = "stranger|acquaintance|friend|partner"
OR_CLOSENESS = f"{RELATIONSHIPS}|0..1"  # a name, or a closeness on the profile's scale


@pytest.mark.parametrize(
    ("command", "term"),
    [
        (("replay",), f"-r, --relationship {OR_CLOSENESS}"),
        (("replay",), "-d, --dominance low|medium|high"),
        (("replay",), "--compare relationship|dominance|audience"),
        (("run",), f"-r, --relationship {OR_CLOSENESS}"),
        (("sweep",), f"-r, --relationship {OR_CLOSENESS}"),
        (("motions", "preview"), f"-r, --relationship {OR_CLOSENESS}"),
        (("motions", "record"), "--kind endurance|avoidance"),
        (("calibrate", "curve"), f"-r, --relationship {RELATIONSHIPS}"),
        (("calibrate", "curve"), "--zone intimate|personal|social|public"),
    ],
)
def test_a_fixed_set_shows_its_values_in_help(command: tuple[str, ...], term: str) -> None:
    assert term in help_terms(command)


def test_calibrate_curve_takes_a_relationship_in_any_case() -> None:
    points = ("--point", "30:0.25", "--point", "10:0.4")
    result = run_cli("calibrate", "curve", "-r", "FRIEND", *points, "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["relationship"] == "friend"
    result = run_cli("calibrate", "curve", "-r", "frend", *points)
    assert result.returncode == 2
    assert "'frend' is not one of stranger, acquaintance, friend, partner" in result.stderr
    assert "did you mean 'friend'?" in result.stderr


def test_a_zone_and_a_motion_kind_take_any_case(tmp_path: Path) -> None:
    zone = run_cli("calibrate", "curve", "-r", "stranger", "--zone", "Personal", "--json")
    assert zone.returncode == 0, zone.stderr
    typo = run_cli("calibrate", "curve", "-r", "stranger", "--zone", "persnal")
    assert typo.returncode == 2 and "did you mean 'personal'?" in typo.stderr
    # the kind is read before anything else: a missing --dir is the first thing said
    kind = run_cli("motions", "record", "new", "--kind", "AVOIDANCE", "--dir", "no", cwd=tmp_path)
    assert kind.returncode == 2 and "the folder no does not exist (--dir)" in kind.stderr
    typo = run_cli("motions", "record", "new", "--kind", "endurnce", cwd=tmp_path)
    assert typo.returncode == 2 and "did you mean 'endurance'?" in typo.stderr


@pytest.mark.parametrize("command", EVERY_COMMAND, ids=" ".join)
def test_usage_lines_name_arguments_plainly(command: tuple[str, ...]) -> None:
    """`Usage: ... replay [OPTIONS] LOG`, never typer's `{LOG}`."""
    usage = run_cli(*command, "--help").stdout.splitlines()[0]
    assert usage.startswith("Usage: ") and "{" not in usage and "}" not in usage, usage


def test_tables_off_a_terminal_cut_no_cell(tmp_path: Path) -> None:
    """Piped, with no COLUMNS: as wide as the table needs (rich's 80 columns gave
    "acquaintan..." and paths folded in two)."""
    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    env["AVOIDCTL_CONFIG_DIR"] = str(tmp_path)
    compare = subprocess.run(
        [sys.executable, "-m", "avoidctl", "replay", str(EXAMPLE), "--compare", "relationship"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert compare.returncode == 0, compare.stderr
    assert "acquaintance" in compare.stdout and "…" not in compare.stdout
    assert "first avoidance (frame)" in compare.stdout
