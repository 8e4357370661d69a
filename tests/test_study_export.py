"""`avoidctl study export` of a study run for real: two participants simulated (`study run
--sim --sim-participant`, so their trials have marks), and a third whose runner was killed
outright mid-trial. The export's every --set key holds the value each trial ran with;
end reasons are codes; the events table has each mark, avoidance and trial end at its
frame and time, as the trial's sidecar, its log and its replay have them; each table's
codebook describes exactly its columns; --frames follows its extension."""

from __future__ import annotations

import csv
import fcntl
import json
import math
import os
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from test_study_run import replay_json

from avoidctl.config.pipeline import load
from avoidctl.devices.virtual.arduino import VirtualArduino
from conftest import DEFAULT_PROFILE, run_cli
from harness import rows, run_simulated_participants, start_study_run, wait_rows

STUDY = """\
title: exported
profile: default
set: ["friend.decay=0.75"]
conditions:
  - {name: alone, relationship: friend, dominance: high, set: {friend.tolerance: 0.8}}
  - {name: watched, relationship: friend, dominance: low, audience: 3,
     set: {expression.enabled: true}}
trial: {duration_s: 6, settle_s: 0.5}
counterbalance: latin_square
questionnaire:
  after_trial:
    - {id: alive, text: "Dead or alive?", kind: likert, points: 5, anchors: [Dead, Alive]}
  at_end:
    - {id: comments, text: "Anything else?", kind: text}
"""
TRIAL_KEYS = ("participant", "position", "attempt")


@dataclass(frozen=True)
class Exported:
    study: Path
    here: Path  # where the tables are written
    trials: list[dict[str, str]]  # trials.csv, exported without options


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def header(path: Path) -> list[str]:
    with path.open(newline="") as handle:
        return next(csv.reader(handle))


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> Exported:
    """The study, run once for the whole session: the suite's workers share it (each
    test writes its own tables beside it)."""
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    here = shared / "study-export"
    with (shared / "study-export.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one worker runs it; the others wait, then read
        if not (here / "trials.csv").exists():
            shutil.rmtree(here, ignore_errors=True)  # a worker that failed part way
            here.mkdir()
            run_study(here)
    return Exported(here / "s", here, read_csv(here / "trials.csv"))


def run_study(here: Path) -> None:
    study = here / "s"
    study.mkdir()
    (study / "study.yaml").write_text(STUDY)
    run_simulated_participants(study, "P01-P02", "tolerance=0.9,reaction_s=0.3,noise_s=0.05")
    with VirtualArduino([400.0]) as away:  # nobody near: P03's first trial runs on
        proc = start_study_run(study, "P03", away.path)
        wait_rows(study / "data" / "P03" / "01-alone.csv", 5, timeout_s=120)
        proc.send_signal(signal.SIGKILL)  # no end is written: a power cut, say
        proc.communicate(timeout=60)
    done = run_cli("study", "export", str(study), "--out", str(here / "trials.csv"))
    assert done.returncode == 0, done.stderr


def whole_rows(log: Path) -> list[dict[str, str]]:
    """The log's rows but a last one cut as it was written (a runner killed mid-row)."""
    logged = rows(log)
    return logged if log.read_bytes().endswith(b"\n") else logged[:-1]


def sidecar(exported: Exported, row: dict[str, str]) -> dict[str, object]:
    log = exported.here / row["log"]
    data: dict[str, object] = json.loads(log.with_suffix(".run.json").read_text())
    return data


def test_every_set_key_holds_the_value_the_trial_ran_with(exported: Exported) -> None:
    """A key a condition does not set is not an empty cell: the trial ran with the
    profile's value (or the study's set), and its cell says which value that was."""
    profile = load(str(DEFAULT_PROFILE)).loaded.profile
    own_tolerance = repr(profile.relationships.friend.tolerance)
    own_expression = "true" if profile.expression.enabled else "false"
    table = exported.trials
    by_condition = {c: [r for r in table if r["condition"] == c] for c in ("alone", "watched")}
    assert {c: len(r) for c, r in by_condition.items()} == {"alone": 3, "watched": 2}
    for row in by_condition["alone"]:
        assert (row["friend.tolerance"], row["expression.enabled"]) == ("0.8", own_expression)
        assert row["audience"] == "0"
    for row in by_condition["watched"]:
        assert (row["friend.tolerance"], row["expression.enabled"]) == (own_tolerance, "true")
        assert row["audience"] == "3"
    assert {row["friend.decay"] for row in table} == {"0.75"}  # the study's own set
    assert {(row["relationship"], row["dominance"]) for row in table} == {
        ("friend", "high"),
        ("friend", "low"),
    }
    book = json.loads((exported.here / "trials.codebook.json").read_text())
    meaning = {column["name"]: column["meaning"] for column in book["columns"]}
    assert "set by condition alone" in meaning["friend.tolerance"]
    assert "set by the study's set" in meaning["friend.decay"]
    assert {column["name"]: column["type"] for column in book["columns"]}["friend.decay"] == (
        "number"
    )


def test_end_reasons_are_codes_with_their_prose_in_the_codebook(exported: Exported) -> None:
    table = exported.trials
    ran = [r for r in table if r["participant"] != "P03"]
    assert [r["end_reason"] for r in ran] == ["settled"] * 4
    assert {r["end_detail"] for r in ran} == {"0.5 s after the first avoidance"}
    [killed] = [r for r in table if r["participant"] == "P03"]
    assert (killed["end_reason"], killed["end_detail"], killed["complete"]) == (
        "not_ended",
        "",
        "false",
    )
    book = json.loads((exported.here / "trials.codebook.json").read_text())
    assert {"settled", "not_ended"} <= set(book["end_reasons"])
    md = (exported.here / "trials.codebook.md").read_text()
    assert f"- `settled`: {book['end_reasons']['settled']}" in md
    # each end `avoidctl run` can give has its own code (its exit statuses, the ROS 2 stop)
    from avoidctl.config.study_codebook import end_code
    from avoidctl.devices.ros2.stop import END_REASON
    from avoidctl.live import run

    statuses = {
        run.EXIT_FAILED: "failed",
        run.EXIT_SENSOR_LOST: "sensor_lost",
        run.EXIT_ARM_LOST: "arm_lost",
        run.EXIT_LOG_FAILED: "log_failed",
        128 + signal.SIGTERM: "terminated",
    }
    assert {status: end_code("why", status) for status in statuses} == statuses
    assert end_code(END_REASON, run.EXIT_OK) == "ros2_stop"
    assert end_code("something new", run.EXIT_OK) == "other"


def test_the_events_table_has_each_event_at_its_frame_and_time(exported: Exported) -> None:
    """One row per mark (its frame and time as the sidecar keeps them, numbered as
    --observed mark:K counts), per avoidance felt, shown and masked (as the trial's replay
    finds them, at the log's frames), and per trial end (after the log's last frame,
    with the table's end code)."""
    events_csv = exported.here / "events.csv"
    done = run_cli(
        *("study", "export", str(exported.study)),
        *("--out", str(exported.here / "with-events.csv"), "--events", str(events_csv)),
    )
    assert done.returncode == 0, done.stderr
    events = read_csv(events_csv)
    table = read_csv(exported.here / "with-events.csv")
    replays = dict(zip([r["log"] for r in table], replay_json(exported.here, table), strict=True))
    assert {e["kind"] for e in events} == {
        "mark",
        "felt_avoidance",
        "shown_avoidance",
        "masked_avoidance",
        "trial_end",
    }  # the study has marks and masked avoidances: each part below is checked
    for row in table:
        mine = [e for e in events if all(e[k] == row[k] for k in TRIAL_KEYS)]
        assert {e["condition"] for e in mine} == {row["condition"]}
        assert [int(e["frame"]) for e in mine] == sorted(int(e["frame"]) for e in mine)
        side = sidecar(exported, row)
        marks = side.get("marks", [])
        assert isinstance(marks, list)
        assert [(e["frame"], e["time_s"], e["value"]) for e in mine if e["kind"] == "mark"] == [
            (str(m["frame"]), repr(m["time_s"]), str(k)) for k, m in enumerate(marks, start=1)
        ]
        assert row["mark_times_s"] == ";".join(repr(m["time_s"]) for m in marks)
        logged = whole_rows(exported.here / row["log"])
        by_frame = {r["frame"]: r for r in logged}
        replayed = replays[row["log"]]
        for kind, key, event in (
            ("felt_avoidance", "felt_avoidances", None),
            ("shown_avoidance", "avoidances", "avoid"),
            ("masked_avoidance", "masked_avoidances", "masked"),
        ):
            found = [e for e in mine if e["kind"] == kind]
            want = replayed[key]
            assert isinstance(want, list)
            assert [(e["frame"], e["value"]) for e in found] == [
                (str(a["frame"]), a["motion"]) for a in want
            ]
            assert [float(e["time_s"]) for e in found] == [a["time_s"] for a in want]
            for e in found:
                assert float(e["time_s"]) == float(by_frame[e["frame"]]["time_s"])
            if event is not None:  # the log marks each avoidance shown or masked
                assert [e["frame"] for e in found] == [
                    r["frame"] for r in logged if r["event"] == event
                ]
                assert [e["value"] for e in found] == [
                    r["motion"] for r in logged if r["event"] == event
                ]
        [end] = [e for e in mine if e["kind"] == "trial_end"]
        assert end["frame"] == logged[-1]["frame"] and end["value"] == row["end_reason"]
        started = float(logged[0]["time_s"])
        assert math.isclose(float(end["time_s"]), started + float(row["duration_s"]))
    book = json.loads((exported.here / "events.codebook.json").read_text())
    assert set(book["event_kinds"]) >= {e["kind"] for e in events}
    assert {e["value"] for e in events if e["kind"] == "trial_end"} <= set(book["end_reasons"])


def test_each_codebook_describes_exactly_its_tables_columns(exported: Exported) -> None:
    done = run_cli(
        *("study", "export", str(exported.study)),
        *("--out", str(exported.here / "book.csv"), "--events", str(exported.here / "ev.csv")),
    )
    assert done.returncode == 0, done.stderr
    for table in ("book", "ev"):
        book = json.loads((exported.here / f"{table}.codebook.json").read_text())
        md = (exported.here / f"{table}.codebook.md").read_text()
        names = [column["name"] for column in book["columns"]]
        assert names == header(exported.here / f"{table}.csv")
        assert book["table"] == f"{table}.csv"
        for column in book["columns"]:
            assert column["type"] in ("string", "integer", "number", "boolean")
            assert column["meaning"]
            assert f"| `{column['name']}` | {column['type']} | {column['unit'] or ''} |" in md
        assert md.count("\n| `") == len(names)
    book = json.loads((exported.here / "book.codebook.json").read_text())
    assert book["items"] == [
        {
            "id": "alive",
            "text": "Dead or alive?",
            "kind": "likert",
            "asked": "after each trial",
            "points": 5,
            "anchors": {"1": "Dead", "5": "Alive"},
        },
        {"id": "comments", "text": "Anything else?", "kind": "text", "asked": "at the end"},
    ]
    assert "- `alive` (likert, after each trial): Dead or alive? (1 = Dead ... 5 = Alive)" in (
        (exported.here / "book.codebook.md").read_text()
    )
    units = {column["name"]: column["unit"] for column in book["columns"]}
    assert (units["alive"], units["duration_s"], units["log"]) == ("1-5", "s", "path")


def test_frames_follow_their_extension(exported: Exported) -> None:
    """--frames FILE.csv is every frame of every trial as CSV, keyed by trial; .parquet
    the same as parquet; any other extension is refused before anything is written, and
    so is .parquet without pyarrow (one line naming the extra)."""
    here, study = exported.here, exported.study
    frames = here / "frames.csv"
    out = ("--out", str(here / "f.csv"))
    done = run_cli("study", "export", str(study), *out, "--frames", str(frames))
    assert done.returncode == 0, done.stderr
    long = read_csv(frames)
    assert header(frames)[:4] == ["participant", "position", "condition", "attempt"]
    for row in exported.trials:
        mine = [f for f in long if all(f[k] == row[k] for k in TRIAL_KEYS)]
        logged = whole_rows(here / row["log"])
        assert [{k: f[k] for k in logged[0]} for f in mine] == logged
        assert {f["condition"] for f in mine} == {row["condition"]}
    assert len(long) == sum(len(whole_rows(here / row["log"])) for row in exported.trials)
    for refused in ("frames.txt", "frames", "frames.csv.gz"):
        done = run_cli("study", "export", str(study), "--out", str(here / "no.csv"), "--frames",
                       str(here / refused))  # fmt: skip
        assert done.returncode == 2 and "Traceback" not in done.stderr
        assert len(done.stderr.splitlines()) == 1, done.stderr
        assert "--frames" in done.stderr and ".csv or .parquet" in done.stderr
        assert not (here / refused).exists() and not (here / "no.csv").exists()
    hide = "import sys; sys.modules['pyarrow'] = None; from avoidctl.cli import main; main()"
    parquet = here / "frames.parquet"
    command = ["study", "export", str(study), "--out", str(here / "no.csv"), "--frames"]
    hidden = subprocess.run(
        [sys.executable, "-c", hide, *command, str(parquet)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert hidden.returncode == 2 and "Traceback" not in hidden.stderr
    assert hidden.stderr.strip().splitlines() == [
        "avoidctl: error: --frames FILE.parquet needs the pyarrow package: "
        "pip install 'avoidctl[study]'"
    ]
    assert not parquet.exists() and not (here / "no.csv").exists()
    pq = pytest.importorskip("pyarrow.parquet")
    done = run_cli("study", "export", str(study), *out, "--frames", str(parquet))
    assert done.returncode == 0, done.stderr
    table = pq.read_table(parquet).to_pylist()
    assert [(f["participant"], f["frame"], f["s"]) for f in table] == [
        (f["participant"], int(f["frame"]), float(f["s"])) for f in long
    ]


def test_no_output_is_written_over_an_input_or_another_output(exported: Exported) -> None:
    here, study = exported.here, exported.study
    log = here / exported.trials[0]["log"]
    before = log.read_bytes()
    trials = here / "trials.csv"
    for args, said in (
        (["--out", str(here / "o.csv"), "--events", str(log)], "--events: is a trial's file"),
        (["--out", str(here / "o.csv"), "--events", str(here / "o.csv")], "is the file of --out"),
        (
            ["--out", str(here / "o.csv"), "--events", str(here / "o.codebook.md")],
            "is the file of --out (its codebook)",
        ),
        (
            ["--out", str(here / "ev.codebook.json"), "--events", str(here / "ev.csv")],
            "--events (its codebook): is the file of --out",
        ),
    ):
        done = run_cli("study", "export", str(study), *args)
        assert done.returncode == 2 and said in done.stderr, done.stderr
    assert log.read_bytes() == before
    assert not (here / "o.csv").exists()
    assert read_csv(trials) == exported.trials
