"""`avoidctl study` end to end: 4 conditions x 4 participants run unattended as real
processes against virtual sensors, one interrupted mid-trial by a real signal and resumed,
and the export checked row by row against each trial's own `avoidctl replay --json`."""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

from avoidctl.config.pipeline import load
from avoidctl.devices.virtual.arduino import VirtualArduino
from conftest import DEFAULT_PROFILE, run_cli
from harness import rows, start_study_run, wait_rows

CONDITIONS = ["friend-high", "friend-medium", "acq-medium", "acq-low"]
STUDY = """\
title: four conditions
profile: default
conditions:
  - {name: friend-high, relationship: friend, dominance: high}
  - {name: friend-medium, relationship: friend, dominance: medium, audience: 2}
  - {name: acq-medium, relationship: acquaintance, dominance: medium,
     set: {acquaintance.tolerance: 1.5}}
  - {name: acq-low, relationship: acquaintance, dominance: low}
trial: {duration_s: 4, settle_s: 0.2}
counterbalance: latin_square
"""
ASKED = """\
briefing: The robot may move away from your hand.
consent: Agreed to take part.
questionnaire:
  after_trial:
    - {id: alive, text: "Dead or alive?", kind: likert, points: 5, anchors: [Dead, Alive]}
    - {id: said, text: "What did it do?", kind: text}
  at_end:
    - {id: comments, text: "Anything else?", kind: text}
"""


def make_study(folder: Path, text: str = STUDY) -> Path:
    study = folder / "s"
    study.mkdir()
    (study / "study.yaml").write_text(text + ASKED)
    return study


def answers_for(folder: Path, number: int) -> Path:
    path = folder / f"answers-{number}.yaml"
    path.write_text(
        textwrap.dedent(f"""\
        after_trial: {{alive: {1 + number % 4}, said: "P{number} saw it"}}
        by_condition: {{friend-high: {{alive: 5}}}}
        at_end: {{comments: "thanks from P{number}"}}
        """)
    )
    return path


def start(study: Path, participant: str, sensor: str, answers: Path) -> subprocess.Popen[str]:
    return start_study_run(study, participant, sensor, "--answers", str(answers))


def test_four_participants_interrupted_resumed_and_exported(tmp_path: Path) -> None:
    study = make_study(tmp_path)
    done = run_cli("study", "plan", str(study), "--participants", "4", "--json")
    assert done.returncode == 0, done.stderr
    order = {p["id"]: p["order"] for p in json.loads(done.stdout)["participants"]}
    assert list(order) == ["P01", "P02", "P03", "P04"]
    for position in range(4):  # a Latin square: each condition once in each position
        assert sorted(o[position] for o in order.values()) == sorted(CONDITIONS)
    pairs = [pair for o in order.values() for pair in itertools.pairwise(o)]
    assert sorted(pairs) == sorted(itertools.permutations(CONDITIONS, 2))  # each after each once
    sensors = [VirtualArduino([10.0]).start() for _ in range(3)] + [VirtualArduino([400.0]).start()]
    try:
        procs = {
            f"P0{k}": start(study, f"P0{k}", sensors[k - 1].path, answers_for(tmp_path, k))
            for k in range(1, 5)
        }
        # P04's hand is away: its first trial runs on, until a real SIGINT stops it
        first = study / "data" / "P04" / f"01-{order['P04'][0]}.csv"
        wait_rows(first, 5)
        procs["P04"].send_signal(signal.SIGINT)
        out, err = procs["P04"].communicate(timeout=60)
        assert procs["P04"].returncode == 130, err
        assert "marked incomplete" in out
        status = json.loads(run_cli("study", "status", str(study), "--json").stdout)
        states = {p["id"]: p["trials"] for p in status["participants"]}
        assert states["P04"] == ["incomplete", "to do", "to do", "to do"]
        interrupted = json.loads(first.with_suffix(".run.json").read_text())
        assert interrupted["study"]["complete"] is False and interrupted["exit_status"] == 130
        # resumed: the interrupted trial is redone under a new name, the rest follow
        sensors[3].hold(10.0)
        procs["P04"] = start(study, "P04", sensors[3].path, answers_for(tmp_path, 4))
        results = {p: proc.communicate(timeout=60) for p, proc in procs.items()}
        codes = {p: proc.returncode for p, proc in procs.items()}
        assert codes == {"P01": 0, "P02": 0, "P03": 0, "P04": 0}, results
    finally:
        for sensor in sensors:
            sensor.stop()
    assert first.exists() and rows(first)  # kept as it was
    redo = first.with_name(first.stem + "-2.csv")
    assert json.loads(redo.with_suffix(".run.json").read_text())["study"]["complete"] is True

    done = run_cli("study", "export", str(study), "--out", str(tmp_path / "trials.csv"))
    assert done.returncode == 0, done.stderr
    with (tmp_path / "trials.csv").open(newline="") as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 17  # 16 trials and the interrupted attempt
    check_rows(tmp_path, table, order)


def check_rows(here: Path, table: list[dict[str, str]], order: dict[str, list[str]]) -> None:
    """Each row against its trial: the plan, the condition's settings, the answers given,
    and the figures of `avoidctl replay LOG --json` for its log (run side by side; each
    log's path is relative to the table's folder, ``here``)."""
    replays = dict(zip([row["log"] for row in table], replay_json(here, table), strict=True))
    sha = hashlib.sha256(DEFAULT_PROFILE.read_text().encode()).hexdigest()
    # where a condition sets no value, the trial ran with the run's (audience 0) or the
    # profile's, and the cell says which value that was
    own = repr(load(str(DEFAULT_PROFILE)).loaded.profile.relationships.acquaintance.tolerance)
    settings = {
        "friend-high": ("friend", "high", "0", own),
        "friend-medium": ("friend", "medium", "2", own),
        "acq-medium": ("acquaintance", "medium", "0", "1.5"),
        "acq-low": ("acquaintance", "low", "0", own),
    }
    for row in table:
        participant, position = row["participant"], int(row["position"])
        number = int(participant[1:])
        assert row["condition"] == order[participant][position - 1]
        relationship, dominance, audience, tolerance = settings[row["condition"]]
        assert (row["relationship"], row["dominance"]) == (relationship, dominance)
        assert (row["audience"], row["acquaintance.tolerance"]) == (audience, tolerance)
        assert row["profile_sha256"] == sha
        incomplete = row["end_reason"] == "interrupted"
        assert row["end_detail"] == ("SIGINT" if incomplete else "0.2 s after the first avoidance")
        assert row["complete"] == ("false" if incomplete else "true")
        assert incomplete == (participant == "P04" and position == 1 and row["attempt"] == "1")
        if not incomplete:
            alive = "5" if row["condition"] == "friend-high" else str(1 + number % 4)
            assert (row["alive"], row["said"]) == (alive, f"P{number} saw it")
            assert row["end_reason"] == "settled"
        assert row["comments"] == f"thanks from P{number}"
        assert row["marks"] == "0" and row["mark_times_s"] == ""
        replayed = replays[row["log"]]
        for key in ("duration_s", "first_avoid_time_s", "mean_intensity", "endurance_share"):
            want = replayed[key]
            assert row[key] == ("" if want is None else repr(float(want))), (row["log"], key)
        assert int(row["avoid_count"]) == replayed["avoid_count"]
        assert (replayed["avoid_count"] > 0) != incomplete  # the hand at 10 cm is avoided
        assert replayed["relationship"] == relationship and replayed["dominance"] == dominance


# `avoidctl replay LOG --json` for each log, one after the other in one interpreter (the
# command itself, as main() runs it; one process, not seventeen start-ups)
REPLAY_EACH = """
import sys
from avoidctl.cli.app import app
for log in sys.argv[1:]:
    app(["replay", log, "--json"], standalone_mode=False)
"""


def replay_json(here: Path, table: list[dict[str, str]]) -> list[dict[str, object]]:
    logs = [str(here / row["log"]) for row in table]
    done = subprocess.run(
        [sys.executable, "-c", REPLAY_EACH, *logs], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in done.stdout.splitlines()]
