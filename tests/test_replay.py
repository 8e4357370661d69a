"""`avoidctl replay` end to end: summaries, the frame CSV, and bad logs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from avoidctl.log import FRAME_COLUMNS, read_frames
from conftest import EXAMPLES, run_cli


def write_log(path: Path, header: str, rows: list[str]) -> Path:
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def replay_json(*args: str) -> dict:
    result = run_cli("replay", *args, "--json")
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_friend_example_json() -> None:
    data = replay_json(
        str(EXAMPLES / "friend_hand_stays.csv"), "--relationship", "friend", "--dominance", "high"
    )
    assert (data["profile"], data["relationship"], data["dominance"]) == (
        "default",
        "friend",
        "high",
    )
    assert data["frames"] == 90
    first = data["avoidances"][0]
    assert set(first) == {"frame", "time_s", "motion", "intensity", "s"}
    assert first["motion"] == "strike" and first["s"] > 0.75
    assert first["intensity"] == pytest.approx(first["s"] / 3.0)
    assert data["max_s"] == pytest.approx(0.25 / 0.3, rel=1e-3)


def test_default_relationship_and_dominance_come_from_profile() -> None:
    data = replay_json(str(EXAMPLES / "friend_hand_stays.csv"))
    assert (data["relationship"], data["dominance"]) == ("friend", "medium")
    assert data["avoidances"][0]["motion"] == "push_away"


@pytest.mark.parametrize(
    ("rel", "distance", "frame"),
    [("friend", 30, 7), ("friend", 10, 3), ("acquaintance", 20, 11), ("acquaintance", 10, 7)],
)
def test_paper_examples_through_the_cli(
    tmp_path: Path, rel: str, distance: int, frame: int
) -> None:
    log = write_log(tmp_path / "hold.csv", "distance_cm", [str(distance)] * 30)
    data = replay_json(str(log), "-r", rel)
    assert data["avoidances"][0]["frame"] == frame
    assert data["avoidances"][0]["time_s"] == pytest.approx(frame / 10)


def test_acquaintance_30_cm_never_avoids(tmp_path: Path) -> None:
    log = write_log(tmp_path / "hold.csv", "distance_cm", ["30"] * 200)
    data = replay_json(str(log), "-r", "acquaintance")
    assert data["avoidances"] == [] and 1.8 < data["max_s"] < 2.0


def test_glitchy_example_with_and_without_median(tmp_path: Path) -> None:
    log = str(EXAMPLES / "approach_retreat_glitches.csv")
    plain = replay_json(log, "-r", "acquaintance")
    assert plain["frames"] == 110 and plain["avoidances"]
    out = tmp_path / "f.csv"
    assert run_cli("replay", log, "--out", str(out)).returncode == 0
    rows = list(read_frames(out))
    blanks = [r for r in rows if r["distance_raw_cm"] == ""]
    assert blanks and all(r["distance_cm"] != "" for r in blanks)
    spike = next(r for r in rows if r["distance_raw_cm"] == "3312.0")
    assert spike["distance_cm"] == "700.0"


def test_frame_csv_columns_and_round_trip(tmp_path: Path) -> None:
    out = tmp_path / "frames.csv"
    result = run_cli(
        "replay",
        str(EXAMPLES / "approach_retreat_glitches.csv"),
        "--out",
        str(out),
        "-r",
        "stranger",
    )
    assert result.returncode == 0, result.stderr
    with out.open() as handle:
        header = next(csv.reader(handle))
    assert tuple(header) == FRAME_COLUMNS
    rows = list(read_frames(out))
    assert [int(r["frame"]) for r in rows] == list(range(1, len(rows) + 1))
    assert {r["phase"] for r in rows} <= {"idle", "endurance", "avoidance"}
    assert all((r["motion"] == "") == (r["phase"] == "idle") for r in rows)
    assert {r["event"] for r in rows} <= {"", "avoid"}
    # n and s read back exactly: s_t = n_t + c*s_{t-1} recomputed from the file's own values
    prev = 0.0
    for r in rows:
        assert float(r["s"]) == float(r["n"]) + 0.7 * prev
        prev = float(r["s"])


def test_replay_twice_is_byte_identical_and_a_frame_log_replays(tmp_path: Path) -> None:
    first, second, third = tmp_path / "1.csv", tmp_path / "2.csv", tmp_path / "3.csv"
    log = str(EXAMPLES / "approach_retreat_glitches.csv")
    for out in (first, second):
        assert run_cli("replay", log, "--out", str(out), "-d", "low").returncode == 0
    assert first.read_bytes() == second.read_bytes()
    # the frame log itself replays (distance_raw_cm wins over distance_cm) to the same frames
    assert run_cli("replay", str(first), "--out", str(third), "-d", "low").returncode == 0
    assert first.read_bytes() == third.read_bytes()


def test_raw_column_wins(tmp_path: Path) -> None:
    log = write_log(tmp_path / "both.csv", "distance_cm,distance_raw_cm", ["700,10"] * 5)
    assert replay_json(str(log))["avoidances"][0]["frame"] == 3


def test_time_column_is_used(tmp_path: Path) -> None:
    log = write_log(
        tmp_path / "t.csv", "time_s,distance_cm", [f"{100 + i * 0.1:.1f},10" for i in range(5)]
    )
    assert replay_json(str(log))["avoidances"][0]["time_s"] == 100.2


def test_text_summary(tmp_path: Path) -> None:
    result = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), "-d", "low")
    assert result.returncode == 0
    assert (
        "90 frames, 9.0 s" in result.stdout
        and "escape" in result.stdout
        and "avoidances" in result.stdout
    )


@pytest.mark.parametrize(
    ("content", "words"),
    [
        ("", ["empty file"]),
        ("time_s,dist\n0.1,30\n", ["no distance column", "'time_s,dist'"]),
        ("time_s;distance_cm\n0.1;30\n", ["no distance column", "comma-separated"]),
        (
            "distance_cm\n30\n31\nthirty\n",
            [":4: distance_cm: expected a finite number, got 'thirty'"],
        ),
        ("distance_cm\n30\nnan\n", [":3: distance_cm", "'nan'"]),
        ("time_s,distance_cm\n0.1,30\n,30\n", [":3: time_s: expected a number, got a blank cell"]),
        ("distance_cm\n", ["no readings"]),
    ],
)
def test_bad_logs(tmp_path: Path, content: str, words: list[str]) -> None:
    log = tmp_path / "bad.csv"
    log.write_text(content)
    result = run_cli("replay", str(log))
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    assert str(log) in result.stderr
    for word in words:
        assert word in result.stderr, result.stderr


def test_missing_and_binary_logs(tmp_path: Path) -> None:
    result = run_cli("replay", str(tmp_path / "none.csv"))
    assert result.returncode == 2 and "none.csv: file not found" in result.stderr
    binary = tmp_path / "bin.csv"
    binary.write_bytes(b"distance_cm\n\xff\xfe\x00\x81\n")
    result = run_cli("replay", str(binary))
    assert result.returncode == 2 and "not a text CSV" in result.stderr


def test_header_case_and_none_cells(tmp_path: Path) -> None:
    log = write_log(tmp_path / "c.csv", "Time_s,Distance_CM", ["0.1,10", "0.2,none", "0.3,10"])
    data = replay_json(str(log))
    assert data["frames"] == 3 and data["avoidances"][0]["frame"] == 3


@pytest.mark.parametrize(
    ("out", "words"),
    [("nodir/x.csv", "the folder nodir does not exist"), (".", "is a folder")],
)
def test_bad_output_paths_exit_2(tmp_path: Path, out: str, words: str) -> None:
    result = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), "--out", out, cwd=tmp_path)
    assert result.returncode == 2 and words in result.stderr and "Traceback" not in result.stderr


def test_out_never_overwrites_its_input(tmp_path: Path) -> None:
    log = tmp_path / "mine.csv"
    log.write_bytes((EXAMPLES / "friend_hand_stays.csv").read_bytes())
    result = run_cli("replay", str(log), "--out", str(log))
    assert result.returncode == 2 and "is the input file itself" in result.stderr
    assert log.read_bytes() == (EXAMPLES / "friend_hand_stays.csv").read_bytes()
