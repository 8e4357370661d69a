"""The study file and its plan: the shipped template runs as it is (here with shorter trials)
under --sim with no terminal; mistakes in a study or answers file are file:line errors;
the counterbalancing schemes do what they promise."""

from __future__ import annotations

import csv
import itertools
import json
import os
import re
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from avoidctl.config.counterbalance import order, williams_rows
from avoidctl.devices.virtual.arduino import VirtualArduino
from conftest import run_cli

TEMPLATE_CONDITIONS = ["friend-high", "friend-medium", "acquaintance-medium", "acquaintance-low"]


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 7])
def test_williams_design(n: int) -> None:
    rows = williams_rows(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    for square in (rows[:n], rows[n:] or rows[:n]):  # each n rows in a row: a Latin square
        for position in range(n):
            assert sorted(row[position] for row in square) == list(range(n))
    pairs = Counter(pair for row in rows for pair in itertools.pairwise(row))
    assert set(pairs) == set(itertools.permutations(range(n), 2))
    assert set(pairs.values()) == {1 if n % 2 == 0 else 2}  # each after each equally often


def test_random_and_fixed_orders() -> None:
    names = [f"c{i}" for i in range(6)]
    assert order("fixed", names, "P01") == names
    first = order("random", names, "P01", seed=3)
    assert first == order("random", names, "P01", seed=3)  # the same at every resume
    assert sorted(first or []) == names
    others = {tuple(order("random", names, f"P{k:02d}", seed=3) or []) for k in range(1, 9)}
    assert len(others) > 1  # seeded per participant
    assert order("latin_square", names, "anna") is None  # a square row needs a number


def test_template_runs_as_it_is_under_sim(tmp_path: Path) -> None:
    done = run_cli("study", "new", "pilot", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    study = tmp_path / "pilot"
    text = (study / "study.yaml").read_text()
    assert "Bartneck" in text and "Godspeed" in text
    schema = json.loads((study / "study.schema.json").read_text())
    assert "conditions" in schema["properties"]
    planned = run_cli("study", "plan", "pilot", "-n", "5", cwd=tmp_path)
    assert "a multiple of 4 keeps it balanced" in planned.stderr  # 5 uses row 1 twice
    table = planned.stdout.splitlines()
    assert table[0].split() == ["participant", "1", "2", "3", "4"]
    plan = {line.split()[0]: line.split()[1:] for line in table[1:]}
    assert sorted(plan["P02"]) == sorted(TEMPLATE_CONDITIONS)
    assert plan["P05"] == plan["P01"]  # the square's rows again from P05 on
    # the template's 10 s trials, shortened for the suite; everything else as shipped
    assert "duration_s: 10\n" in text
    (study / "study.yaml").write_text(text.replace("duration_s: 10\n", "duration_s: 0.5\n"))
    env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(tmp_path / "config")}
    command = [sys.executable, "-m", "avoidctl", "study", "run", "pilot", "-P", "P02"]
    answers = tmp_path / "answers.json"
    answers.write_text(json.dumps({"after_trial": {"alive": 4}, "at_end": {"comments": "ok"}}))
    done = subprocess.run(
        [*command, "--sim", "--yes", "--answers", str(answers)],
        cwd=tmp_path,
        env=env,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert "P02: all 4 trials done" in done.stdout
    logs = sorted((study / "data" / "P02").glob("*.csv"))
    assert [re.sub(r"^\d+-", "", p.stem) for p in logs] == plan["P02"]
    for log in logs:
        side = json.loads(log.with_suffix(".run.json").read_text())
        assert side["simulated"] is True and side["study"]["complete"] is True
        assert set(side["study"]["answers"]) == {
            "humanlike", "conscious", "alive", "lifelike", "responsive", "relaxed", "described"
        }  # fmt: skip
        given = {k: v for k, v in side["study"]["answers"].items() if v is not None}
        assert given == {"alive": 4}  # the rest, not in the answers file, left empty
        assert side["source"]["profile"]["path"] == str((study / "profile.yaml").absolute())
    again = run_cli("study", "run", "pilot", "-P", "P02", "--sim", "--yes", cwd=tmp_path)
    assert again.returncode == 0 and "all 4 trials done" in again.stdout
    assert sorted((study / "data" / "P02").glob("*.csv")) == logs  # nothing run twice


BAD_STUDY = """\
title: bad
profile: default
conditions:
  - {name: a, relationship: freind, dominance: high}
  - {name: b, relationship: friend, dominance: loud}
  - name: c
    set: {friend.tolerance: -1}
trial: {duration_s: 10, setle_s: 2}
"""


def test_study_mistakes_are_file_line_errors(tmp_path: Path) -> None:
    first, second = tmp_path / "first.yaml", tmp_path / "second.yaml"
    first.write_text(BAD_STUDY)
    second.write_text(
        BAD_STUDY.replace("loud", "low").replace("setle", "settle").replace("freind", "friend")
    )
    done = run_cli("study", "validate", str(first), str(second))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert f"{first}:5: conditions.1.dominance" in done.stderr
    assert (  # one message for a word that is no relationship, not one per type it could be
        f"{first}:4: conditions.0.relationship: expected one of stranger, acquaintance, "
        "friend, partner, or a closeness in [0, 1], got 'freind'\n" in done.stderr
    )
    assert f"{first}:8: trial.setle_s: unknown key (did you mean 'settle_s'?)" in done.stderr
    assert f"{second}:6: conditions.2: condition 'c'" in done.stderr  # the profile refuses it
    assert "friend.tolerance" in done.stderr
    study = tmp_path / "s"
    study.mkdir()
    (study / "study.yaml").write_text(STUDY_WITH_ITEMS)
    answers = tmp_path / "answers.yaml"
    answers.write_text("after_trial:\n  alive: 4\nby_condition:\n  zz: {}\n")
    done = run_cli("study", "run", str(study), "-P", "P01", "--sim", "--answers", str(answers))
    assert done.returncode == 2
    assert f"{answers}:2: after_trial.alive: expected a whole number from 1 to 3" in done.stderr
    assert f"{answers}:4: by_condition.zz: no such condition (a)" in done.stderr
    assert not (study / "data" / "P01").exists()  # nothing run


STUDY_WITH_ITEMS = """\
title: items
profile: default
conditions: [{name: a}]
trial: {duration_s: 0.5}
questionnaire:
  after_trial: [{id: alive, text: "?", points: 3}]
"""


def test_export_frames_and_figure(tmp_path: Path) -> None:
    pytest.importorskip("pyarrow")
    pytest.importorskip("matplotlib")
    import pyarrow.parquet as pq

    study = tmp_path / "s"
    study.mkdir()
    (study / "study.yaml").write_text(
        STUDY_WITH_ITEMS.replace("[{name: a}]", "[{name: a}, {name: b}]")
    )
    answers = tmp_path / "answers.json"
    answers.write_text(
        json.dumps({"after_trial": {"alive": 2}, "by_condition": {"b": {"alive": 3}}})
    )
    with VirtualArduino([10.0]) as sensor:
        done = run_cli(
            *("study", "run", str(study), "-P", "P01", "--sensor", sensor.path, "--arm", "none"),
            *("--yes", "--answers", str(answers)),
        )
    assert done.returncode == 0, done.stderr
    out, frames, fig = tmp_path / "t.csv", tmp_path / "f.parquet", tmp_path / "fig.png"
    done = run_cli(
        "study", "export", str(study), "-o", str(out), "--frames", str(frames), "--plot", str(fig)
    )
    assert done.returncode == 0, done.stderr
    with out.open(newline="") as handle:
        table = list(csv.DictReader(handle))
    assert [(r["condition"], r["alive"]) for r in table] == [("a", "2"), ("b", "3")]
    long = pq.read_table(frames).to_pylist()
    for row in table:
        with (out.parent / row["log"]).open(newline="") as handle:
            logged = list(csv.DictReader(handle))
        mine = [f for f in long if f["position"] == int(row["position"])]
        assert len(mine) == len(logged) and {f["condition"] for f in mine} == {row["condition"]}
        assert [f["s"] for f in mine] == [float(r["s"]) for r in logged]
    assert fig.stat().st_size > 10_000


def test_a_trial_run_but_not_answered_gets_only_its_questions(tmp_path: Path) -> None:
    study = tmp_path / "s"
    study.mkdir()
    (study / "study.yaml").write_text(STUDY_WITH_ITEMS)
    answers = tmp_path / "answers.yaml"
    answers.write_text("after_trial: {alive: 3}\n")
    with VirtualArduino([10.0]) as sensor:
        devices = ("--sensor", sensor.path, "--arm", "none")
        # Enter starts the trial; then standard input ends before the questions
        done = run_cli("study", "run", str(study), "-P", "P01", *devices, stdin="\n")
        assert done.returncode == 2 and "standard input is closed" in done.stdout
        status = json.loads(run_cli("study", "status", str(study), "--json").stdout)
        assert status["participants"][0]["trials"] == ["unanswered"]
        again = ("--yes", "--answers", str(answers))
        done = run_cli("study", "run", str(study), "-P", "P01", *devices, *again)
        assert done.returncode == 0, done.stderr
    [log] = (study / "data" / "P01").glob("*.csv")  # not run again
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["study"]["complete"] is True and side["study"]["answers"] == {"alive": 3}


def test_study_run_takes_every_device_option_of_run() -> None:
    """`study run` borrows `run`'s own options; each must be a RunOptions field."""
    import dataclasses
    import inspect

    from avoidctl.cli.run import run
    from avoidctl.cli.study import STUDY_SETS, study_run
    from avoidctl.live.setup import RunOptions

    fields = {f.name for f in dataclasses.fields(RunOptions)}
    borrowed = [p for p in inspect.signature(run).parameters if p not in STUDY_SETS]
    assert "sim" in borrowed and set(borrowed) <= fields
    assert set(borrowed) <= set(inspect.signature(study_run).parameters)


def test_validate_notes_an_audience_the_profile_ignores(tmp_path: Path) -> None:
    """Legal, and easy to miss: a condition's audience with the expression off changes
    nothing. Noted at its line; not for a condition that turns the expression on."""
    path = tmp_path / "watched.yaml"
    path.write_text(
        "title: watched\n"
        "profile: default\n"
        "conditions:\n"
        "  - {name: alone, relationship: stranger}\n"
        "  - {name: seen, relationship: stranger, audience: 3}\n"
        "  - name: masked\n"
        "    relationship: stranger\n"
        "    audience: 3\n"
        "    set: {expression.enabled: true}\n"
        "trial: {duration_s: 10}\n"
    )
    done = run_cli("study", "validate", str(path))
    assert done.returncode == 0, done.stderr
    assert done.stdout == f"{path}: ok\n"
    assert done.stderr == (
        f"avoidctl: note: {path}:5: conditions.1.audience: condition 'seen' sets audience 3, "
        "but expression is off for it: the audience changes nothing (the condition's "
        "set: {expression.enabled: true} turns it on)\n"
    )


def test_a_word_yaml_reads_as_a_boolean_is_told_to_be_quoted(tmp_path: Path) -> None:
    path = tmp_path / "study.yaml"
    path.write_text(
        "title: t\nprofile: default\nconditions:\n  - {name: off}\n  - {name: on}\n"
        "trial: {duration_s: 10}\n"
    )
    done = run_cli("study", "validate", str(path))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    hint = "(YAML reads yes, no, on, off as true or false, ~ and null as nothing: quote it)"
    assert f"{path}:4: conditions.0.name: Input should be a valid string, got False {hint}" in (
        done.stderr
    )
    assert f"{path}:5: conditions.1.name: Input should be a valid string, got True {hint}" in (
        done.stderr
    )
    path.write_text(path.read_text().replace("off", "'off'").replace("{name: on}", "{name: 'on'}"))
    assert run_cli("study", "validate", str(path)).returncode == 0
