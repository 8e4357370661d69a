"""CSV files as spreadsheets write them load (issue 12, point 11): a UTF-8 byte order
mark is accepted wherever avoidctl reads a CSV, and a row with a field too many or too
few is an error naming its file and line, never a reading quietly lost or made up."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from avoidctl.errors import InputError
from avoidctl.records.calibration_tables import stations_from_csv
from avoidctl.records.distance_log import read_distance_log
from avoidctl.records.frame_log import FRAME_COLUMNS
from conftest import EXAMPLES, run_cli

BOM = b"\xef\xbb\xbf"


def write(path: Path, *lines: str, bom: bool = True, newline: str = "\r\n") -> Path:
    """A file as Excel's "CSV UTF-8" writes one: a BOM and CRLF line ends."""
    path.write_bytes((BOM if bom else b"") + newline.join([*lines, ""]).encode())
    return path


def problem(path: Path) -> str:
    with pytest.raises(InputError) as caught:
        list(read_distance_log(path).blocks())
    return str(caught.value)


# --- a byte order mark ------------------------------------------------------------------


def test_a_bom_does_not_hide_time_s(tmp_path: Path) -> None:
    log = write(tmp_path / "bom.csv", "time_s,distance_cm", "0.1,30", "0.25,none", "0.4,30")
    read = read_distance_log(log)
    assert read.times_s == [0.1, 0.25, 0.4] and read.readings == [30.0, None, 30.0]
    result = run_cli("replay", str(log), "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["frames"] == 3


def test_a_bom_before_a_row_by_row_problem_keeps_the_time_column_and_lines(
    tmp_path: Path,
) -> None:
    """The row-by-row reading (the quick one gave up) also reads past the BOM, again."""
    log = write(tmp_path / "bom.csv", "time_s,distance_cm", "0.1,30", "0.2,30", "0.2,30")
    assert problem(log) == f"{log}:4: time_s: time_s must increase: 0.2 after 0.2"


def test_a_time_going_back_is_said_with_its_digits(tmp_path: Path) -> None:
    """Not rounded to six digits, which would read 199999 after 199999."""
    log = write(
        tmp_path / "t.csv", "time_s,distance_cm", "199998.8,30", "199999.1,30", "199998.9,30"
    )
    assert problem(log) == f"{log}:4: time_s: time_s must increase: 199998.9 after 199999.1"


@pytest.mark.parametrize(
    "lines",
    [
        ["distance_cm", "30", "", "none", "30"],  # split as plain lines
        ["distance_cm", '"30"', "", '"none"', "30"],  # quoted: the csv module
        ["Distance_CM", "30 ", "", "NONE", "30"],
    ],
)
def test_a_bom_in_a_one_column_log(tmp_path: Path, lines: list[str]) -> None:
    log = write(tmp_path / "one.csv", *lines, "", "")
    assert read_distance_log(log).readings == [30.0, None, None, 30.0]
    assert run_cli("replay", str(log)).returncode == 0


def test_a_bom_in_a_calibration_csv(tmp_path: Path) -> None:
    pairs = write(tmp_path / "pairs.csv", "true_cm,raw_cm", "10,10.2", "10,", "60,60.1")
    assert [(s.true_cm, s.raw) for s in stations_from_csv(pairs)] == [
        (10.0, [10.2, None]),
        (60.0, [60.1]),
    ]
    out = tmp_path / "cal.json"
    result = run_cli("calibrate", "sensor", "--from-csv", str(pairs), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert out.is_file()


# --- a field too many -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("lines", "line"),
    [
        (["time_s,distance_cm", "0.1,30", "0.2,30", "0.3,30,12", "0.4,30"], 4),
        (["distance_cm,time_s", "30,0.1", "30,0.2,", "30,0.3"], 3),  # a trailing comma
        (["distance_cm", "30", "31", "32,5", "33"], 4),  # one column, plain
        (["distance_cm", '"30"', "31", '"32",5', "33"], 4),  # one column, quoted
        (["frame,distance_raw_cm,s", "1,30,0", "2,30,0,x", *["3,30,0"] * 50], 3),
    ],
)
def test_a_row_with_more_fields_than_the_header_names_its_line(
    tmp_path: Path, lines: list[str], line: int
) -> None:
    log = write(tmp_path / "extra.csv", *lines, bom=False, newline="\n")
    fields = len(lines[line - 1].split(","))
    assert problem(log).startswith(f"{log}:{line}: {fields} fields, but the header names")
    result = run_cli("replay", str(log))
    assert result.returncode == 2 and f"extra.csv:{line}: " in result.stderr
    assert "Traceback" not in result.stderr


def test_a_calibration_row_with_a_field_too_many_names_its_line(tmp_path: Path) -> None:
    pairs = write(tmp_path / "pairs.csv", "true_cm,raw_cm", "10,10", "30,30,29", "60,60")
    result = run_cli(
        "calibrate", "sensor", "--from-csv", str(pairs), "--out", str(tmp_path / "c.json")
    )
    assert result.returncode == 2 and "pairs.csv:3: 3 fields, but the header names 2" in (
        result.stderr
    )
    assert not (tmp_path / "c.json").exists()


# --- a field too few --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("lines", "line", "field"),
    [
        (["time_s,distance_cm", "0.1,30", "0.2,30", "0.3"], 4, "distance_cm"),  # torn
        (["distance_cm,time_s", "30,0.1", "30", "30,0.3"], 3, "time_s"),
        (["frame,time_s,distance_raw_cm,s", "1,0.1,30,0", "2,0.2"], 3, "distance_raw_cm"),
    ],
)
def test_a_row_too_short_for_a_column_names_its_line(
    tmp_path: Path, lines: list[str], line: int, field: str
) -> None:
    log = write(tmp_path / "short.csv", *lines, bom=False, newline="\n")
    assert problem(log).startswith(f"{log}:{line}: {field}: the row ends after")
    result = run_cli("replay", str(log))
    assert result.returncode == 2 and f"short.csv:{line}: {field}: " in result.stderr


def test_a_torn_last_row_without_a_newline_is_not_a_missing_reading(tmp_path: Path) -> None:
    log = tmp_path / "torn.csv"
    log.write_text("time_s,distance_cm\n0.1,30\n0.2,30\n0.3")
    assert problem(log).startswith(f"{log}:4: distance_cm: the row ends after 1")


def test_a_shorter_row_holding_every_column_read_still_reads(tmp_path: Path) -> None:
    """A spreadsheet may leave out a row's empty cells at the end: what is read is there."""
    log = write(tmp_path / "notes.csv", "time_s,distance_cm,note", "0.1,30,start", "0.2,31")
    assert read_distance_log(log).readings == [30.0, 31.0]


def test_an_empty_line_is_still_a_missing_reading_in_a_one_column_log(tmp_path: Path) -> None:
    log = write(tmp_path / "one.csv", "distance_cm", "30", "", "30", bom=False, newline="\n")
    assert read_distance_log(log).readings == [30.0, None, 30.0]


def test_a_calibration_row_too_short_names_its_line(tmp_path: Path) -> None:
    pairs = write(tmp_path / "pairs.csv", "true_cm,raw_cm", "10,10", "30", "60,60")
    with pytest.raises(InputError) as caught:
        stations_from_csv(pairs)
    assert str(caught.value).startswith(f"{pairs}:3: raw_cm: the row ends after 1")


def test_an_undecodable_calibration_csv_is_a_clear_error(tmp_path: Path) -> None:
    pairs = tmp_path / "pairs.csv"
    pairs.write_bytes(b"true_cm,raw_cm\n10,\xff\xfe\n")
    result = run_cli(
        "calibrate", "sensor", "--from-csv", str(pairs), "--out", str(tmp_path / "c.json")
    )
    assert result.returncode == 2 and "not a text CSV file" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_frame_log_cut_inside_its_last_row_is_refused(tmp_path: Path) -> None:
    """A frame log's rows are written whole, so a row with fewer fields than the header
    was torn, even when the cut falls inside the distance (399.6 -> 39): refused when a
    line end follows it; left out and said when it is the last, without its line end."""
    frames = tmp_path / "frames.csv"
    made = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), "--out", str(frames))
    assert made.returncode == 0, made.stderr
    lines = frames.read_text().splitlines()
    cut = lines[-1].split(",")
    torn = tmp_path / "torn.csv"
    torn.write_text("\n".join([*lines[:-1], ",".join(cut[:3])[:-1]]) + "\n")
    result = run_cli("replay", str(torn))
    assert result.returncode == 2, result.stdout
    width = len(FRAME_COLUMNS)
    assert f"torn.csv:{len(lines)}: the row has 3 of the header's {width} fields" in result.stderr
    torn.write_text("\n".join([*lines[:-1], ",".join(cut[:3])[:-1]]))
    result = run_cli("replay", str(torn), "--json")
    assert result.returncode == 0, result.stderr
    assert f"torn.csv: line {len(lines)}: the last row has no line end" in result.stderr
    # a hand-made log may leave out trailing cells and its last newline: still read
    plain = tmp_path / "plain.csv"
    plain.write_text("time_s,distance_cm,note\n0.1,30,start\n0.2,31")
    assert run_cli("replay", str(plain), "--json").returncode == 0
