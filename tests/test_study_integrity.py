"""A study's data stays what it was: one runner per participant (a second `avoidctl study
run` of a participant being run is refused at once, naming the first; a dead runner's lock
is taken over, said; another spelling of a participant is refused), and a trial keeps its
condition, settings and design when study.yaml changes (real processes, a real lock)."""

from __future__ import annotations

import csv
import json
import signal
from pathlib import Path

from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.records.participant_lock import identity, lock_path
from conftest import run_cli
from harness import run_simulated_participants, start_study_run, wait_rows

STUDY = """\
title: a lock
profile: default
conditions:
  - {name: near, relationship: friend, dominance: high}
  - {name: far, relationship: acquaintance, dominance: low}
trial: {duration_s: 30, settle_s: 0.2}
counterbalance: latin_square
"""


def make_study(folder: Path) -> Path:
    study = folder / "s"
    study.mkdir()
    (study / "study.yaml").write_text(STUDY)
    return study


def study_run(study: Path, participant: str, sensor: str) -> list[str]:
    return ["study", "run", str(study), "-P", participant, "--sensor", sensor]


def run_with_hand_at(study: Path, participant: str, distance_cm: float) -> tuple[int, str, str]:
    """A whole `study run` of the participant, the virtual hand held at ``distance_cm``."""
    hand = VirtualArduino([distance_cm]).start()
    try:
        proc = start_study_run(study, participant, hand.path)
        out, err = proc.communicate(timeout=90)
    finally:
        hand.stop()
    return proc.returncode, out, err


def test_one_participant_is_run_by_one_runner(tmp_path: Path) -> None:
    study = make_study(tmp_path)
    plan = json.loads(run_cli("study", "plan", str(study), "-n", "3", "--json").stdout)
    opening = plan["participants"][2]["order"][0]  # P03's first condition
    away = VirtualArduino([400.0]).start()  # nobody near: the first trial runs on
    try:
        first = start_study_run(study, "P03", away.path)
        wait_rows(study / "data" / "P03" / f"01-{opening}.csv", 3)
        for spelling in ("P03", "p3", "P003"):
            done = run_cli(*study_run(study, spelling, away.path), "--arm", "none", "--yes")
            assert done.returncode == 2, done.stderr
            assert f"is being run by another `avoidctl study run` (PID {first.pid}," in done.stderr
        files = sorted(p.name for p in (study / "data").rglob("*") if p.is_file())
        first.send_signal(signal.SIGINT)
        _, err = first.communicate(timeout=60)
        assert first.returncode == 130, err
    finally:
        away.stop()
    # nothing of the refused runners: one attempt, in one folder
    assert files == [".p3.lock", f"01-{opening}.csv", f"01-{opening}.run.json"]
    assert [p.name for p in (study / "data").iterdir() if p.is_dir()] == ["P03"]
    assert lock_path(study / "data", "P03").read_text() == ""  # released, as it ended


def test_a_dead_runners_lock_is_taken_over_and_said(tmp_path: Path) -> None:
    """A runner killed outright (SIGKILL, a power cut) leaves its lock file naming it, but
    holds no lock: the next run takes it over, says so, and runs."""
    study = make_study(tmp_path)
    (study / "data").mkdir()
    lock_path(study / "data", "P01").write_text("999999 2026-01-02T03:04:05+00:00\n")
    code, out, err = run_with_hand_at(study, "P01", 10.0)
    assert code == 0, err
    assert "taking over the lock of an earlier `study run` of P01 (PID 999999, started " in out
    status = json.loads(run_cli("study", "status", str(study), "--json").stdout)
    assert status["participants"] == [{"id": "P01", "trials": ["done", "done"]}]


def test_another_spelling_of_a_participant_in_the_data_is_refused(tmp_path: Path) -> None:
    study = make_study(tmp_path)
    (study / "data" / "P01").mkdir(parents=True)
    for spelling in ("p01", "P1", "P0001"):
        done = run_cli(*study_run(study, spelling, "loop://"), "--arm", "none", "--yes")
        assert done.returncode == 2, done.stderr
        assert "did you mean P01?" in done.stderr
    assert sorted(p.name for p in (study / "data").iterdir() if p.is_dir()) == ["P01"]


def test_ids_are_one_participant_up_to_case_and_leading_zeros() -> None:
    assert identity("P01") == identity("p1") == identity("P0001") == "p1"
    assert identity("P10") != identity("P1")
    assert identity("S2-07") == identity("s02-7")
    assert identity("P01") != identity("Q01")


CHANGED = """\
title: a lock, edited
profile: default
conditions:
  - {name: near, relationship: partner, dominance: low}
  - {name: mid, relationship: 0.5, dominance: medium}
trial: {duration_s: 30, settle_s: 0.2}
counterbalance: latin_square
"""


def export(study: Path) -> list[dict[str, str]]:
    out = study.parent / f"trials-{len(list(study.parent.glob('trials-*')))}.csv"
    done = run_cli("study", "export", str(study), "--out", str(out))
    assert done.returncode == 0, done.stderr
    with out.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_a_trial_stays_what_it_was_when_the_study_changes(tmp_path: Path) -> None:
    """Trials run; then a condition is edited and another removed from study.yaml. The
    export and status keep each trial as it ran (its condition, its settings, its design),
    flagged outside today's design; the participant is not continued under the changed
    design unless --accept-changes; a new participant runs under the new one."""
    study = make_study(tmp_path)
    code, _, err = run_with_hand_at(study, "P01", 10.0)
    assert code == 0, err
    before = export(study)
    (study / "study.yaml").write_text(CHANGED)
    after = export(study)
    status = run_cli("study", "status", str(study), "--json")
    validate = run_cli("study", "validate", str(study))
    again = run_cli(*study_run(study, "P01", "loop://"), "--arm", "none", "--yes")
    files = sorted(p.name for p in (study / "data" / "P01").iterdir())
    accepted = run_cli(
        *study_run(study, "P01", "loop://"), "--arm", "none", "--yes", "--accept-changes"
    )
    code, _, err = run_with_hand_at(study, "P02", 10.0)
    assert code == 0, err
    keys = ("participant", "position", "condition", "relationship", "dominance", "log")
    assert [{k: r[k] for k in keys} for r in after[:2]] == [{k: r[k] for k in keys} for r in before]
    assert {r["condition"]: (r["relationship"], r["dominance"]) for r in after[:2]} == {
        "near": ("friend", "high"),
        "far": ("acquaintance", "low"),
    }
    assert [r["in_design"] for r in before] == ["true", "true"]
    assert [r["in_design"] for r in after[:2]] == ["false", "false"]
    assert after[0]["design"] == before[0]["design"] != ""
    assert json.loads(status.stdout)["participants"] == [{"id": "P01", "trials": ["done", "done"]}]
    assert "condition far is no longer in the design" in status.stderr
    assert "condition near was relationship friend, dominance high, is now" in status.stderr
    assert validate.returncode == 0, validate.stderr
    assert validate.stderr.count("outside today's design") == 2
    assert again.returncode == 2, again.stderr
    assert "P01's earlier trials ran under another design" in again.stderr
    assert files == sorted(p.name for p in (study / "data" / "P01").iterdir())  # nothing new
    assert accepted.returncode == 0, accepted.stderr  # its places are done: nothing to run
    assert "going on under today's design (--accept-changes)" in accepted.stdout
    newest = export(study)
    p02 = [r for r in newest if r["participant"] == "P02"]
    assert sorted(r["condition"] for r in p02) == ["mid", "near"]
    assert {r["in_design"] for r in p02} == {"true"}
    assert p02[0]["design"] != before[0]["design"]
    assert [r for r in newest if r["participant"] == "P01"] == after[:2]


def test_a_torn_trial_and_one_without_its_sidecar_are_exported_not_dropped(
    tmp_path: Path,
) -> None:
    """An interrupted trial whose log lost its last 20 bytes is a row, incomplete, with the
    figures of its whole rows and the torn line named; a trial log whose sidecar is gone
    is a row without figures; both are said. The export never stops for one trial, and a
    participant with a log left without its sidecar goes on under a new name."""
    study = make_study(tmp_path)
    away = VirtualArduino([400.0]).start()
    try:
        proc = start_study_run(study, "P01", away.path)
        folder = study / "data" / "P01"
        wait_rows(folder / "01-near.csv", 15)  # P01: the square's first row, near first
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
    finally:
        away.stop()
    torn = folder / "01-near.csv"
    whole_rows = len(torn.read_text().splitlines()) - 1
    torn.write_bytes(torn.read_bytes()[:-20])
    stray = folder / "02-far.csv"
    stray.write_text(torn.read_text())  # a log whose sidecar never came (copied in by hand)
    done = run_cli("study", "export", str(study), "--out", str(tmp_path / "t.csv"))
    assert done.returncode == 0, done.stderr
    with (tmp_path / "t.csv").open(newline="") as handle:
        table = list(csv.DictReader(handle))
    assert [(r["position"], r["condition"], r["complete"]) for r in table] == [
        ("1", "near", "false"),
        ("2", "far", "false"),
    ]
    first, second = table
    assert first["problem"].startswith(f"line {whole_rows + 1}: the last row has no line end")
    assert f"the {whole_rows - 1} rows before it used" in first["problem"]
    assert float(first["duration_s"]) > 0 and first["avoid_count"] == "0"
    assert second["problem"].startswith("no sidecar") and second["duration_s"] == ""
    assert "01-near.csv: line" in done.stderr and "02-far.csv: has no sidecar" in done.stderr
    status = json.loads(run_cli("study", "status", str(study), "--json").stdout)
    assert status["participants"] == [{"id": "P01", "trials": ["incomplete", "to do"]}]
    stray_text = stray.read_text()
    code, _, err = run_with_hand_at(study, "P01", 10.0)
    assert code == 0, err
    assert (folder / "01-near-2.csv").exists() and (folder / "02-far-2.csv").exists()
    assert stray.read_text() == stray_text and not stray.with_suffix(".run.json").exists()


def test_a_simulated_participant_marks_where_its_robot_would_avoid(tmp_path: Path) -> None:
    """`study run --participants P01-P02 --sim --sim-participant ...` runs both, and each
    complete trial gets the mark of a robot with the participant's tolerance: its first
    avoidance on the trial's own log, replayed under that tolerance (as the fit predicts
    it), plus the reaction time and the seeded noise, both recorded; then the export
    carries the marks into the fit."""
    import random

    study = make_study(tmp_path)
    (study / "study.yaml").write_text(
        STUDY.replace("{duration_s: 30, settle_s: 0.2}", "{duration_s: 8}").replace(
            "relationship: acquaintance", "relationship: friend"
        )
    )
    run_simulated_participants(study, "P01-P02", "tolerance=0.9,reaction_s=0.3,noise_s=0.05")
    logs = sorted((study / "data").glob("P0*/*.csv"))
    assert [p.parent.name for p in logs] == ["P01", "P01", "P02", "P02"]
    for log in logs:
        side = json.loads(log.with_suffix(".run.json").read_text())
        record = side["study"]["sim_participant"]
        assert record["values"] == {"tolerance": 0.9} and record["reaction_s"] == 0.3
        assert record["seed"] == f"{log.parent.name}/{side['study']['position']}/1"
        replayed = run_cli(
            "replay", str(log), "--set", "friend.tolerance=0.9", "--json", cwd=tmp_path
        )
        first = json.loads(replayed.stdout)["avoidances"][0]
        late = 0.3 + random.Random(record["seed"]).gauss(0.0, 0.05)
        with log.open(newline="") as handle:
            clock = [float(row["time_s"]) for row in csv.DictReader(handle)]
        [mark] = side["marks"]
        assert mark["by"] == "sim-participant"
        # the moment it marks, less its reaction: within the frame of the first avoidance
        # (the fit's prediction of it, whether at the frame or inside it)
        before = clock[first["frame"] - 2] if first["frame"] > 1 else clock[0] - 0.1
        assert before < mark["time_s"] - late <= first["time_s"] + 1e-9, (mark, first)
        assert clock[mark["frame"] - 1] <= mark["time_s"] < clock[mark["frame"]]
    table = tmp_path / "trials.csv"
    assert run_cli("study", "export", str(study), "--out", str(table)).returncode == 0
    fit = run_cli("fit", str(table), "--params", "tolerance", "--grid", "128", "--json")
    assert fit.returncode == 0, fit.stderr
    assert json.loads(fit.stdout)["trials"] == 4
