"""`avoidctl replay` end to end: summaries, the frame CSV, and bad logs."""

from __future__ import annotations

import csv
import json
import math
import random
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avoidctl.analysis.replay.stepping import BLOCK_FRAMES
from avoidctl.config.pipeline import Pipeline
from avoidctl.errors import InputError
from avoidctl.records.distance_log import read_distance_log
from avoidctl.records.frame_log import (
    ADDED_COLUMNS,
    FRAME_COLUMNS,
    FrameWriter,
    partial_path,
    read_frames,
)
from avoidctl.step.envelope import Commands
from avoidctl.step.model import Frames
from conftest import EXAMPLES, REPO, pipeline, run_cli, step_one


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
        ("distance_cm\n\n\n", ["no readings"]),
        ("distance_cm\n30\n\nthirty\n", [":4: distance_cm: expected a finite number"]),
        (
            "time_s,distance_cm\n0.1,30\n0.3,30\n0.2,30\n",
            [":4: time_s: time_s must increase: 0.2 after 0.3"],
        ),
        ("time_s,distance_cm\n0.1,30\n0.1,30\n", [":3: time_s: time_s must increase"]),
        ("distance_cm,distance_cm\n30,40\n", [":1: the header names distance_cm twice"]),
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


@pytest.mark.parametrize("fast", [True, False])
def test_an_empty_line_of_a_one_column_log_is_a_missing_reading(tmp_path: Path, fast: bool) -> None:
    """As pandas writes NaN in a one-column CSV; empty lines at the very end are not data.
    (An odd cell sends the reader row by row; both ways read the same.)"""
    rows = ["30", "", "none", "", "30", "", ""] if fast else ["30", "", "none", "", "30 ", "", ""]
    log = write_log(tmp_path / "one.csv", "distance_cm", rows)
    assert read_distance_log(log).readings == [30.0, None, None, None, 30.0]
    two = write_log(tmp_path / "two.csv", "time_s,distance_cm", ["0.1,30", "", "0.2,30", ""])
    assert read_distance_log(two).readings == [30.0, 30.0]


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
    profile = tmp_path / "mine.yaml"
    profile.write_bytes((REPO / "personalities" / "default.yaml").read_bytes())
    result = run_cli("replay", str(log), "--out", str(log))
    assert result.returncode == 2 and "is the input log mine.csv" in result.stderr
    assert log.read_bytes() == (EXAMPLES / "friend_hand_stays.csv").read_bytes()
    result = run_cli("replay", str(log), "-p", str(profile), "--out", str(profile))
    assert result.returncode == 2 and "mine.yaml: --out: is the profile" in result.stderr
    assert profile.read_bytes() == (REPO / "personalities" / "default.yaml").read_bytes()


SIDECAR_OUTS = [
    ["replay", "mine.csv", "--out", "{name}"],
    ["export", "mine.csv", "--format", "mcap", "--out", "{name}"],
    ["export", "mine.csv", "--format", "csv", "--out", "{name}"],
    ["sweep", "mine.csv", "-r", "friend", "--param", "decay=0.5", "--out", "{name}"],
]


@pytest.mark.parametrize("name", ["mine.run.json", "mine.json"])
@pytest.mark.parametrize("command", SIDECAR_OUTS, ids=lambda c: " ".join(c[:2]))
def test_out_is_never_its_logs_sidecar(tmp_path: Path, command: list[str], name: str) -> None:
    """A run's sidecar, RUN.run.json (or RUN.json, as earlier runs named it), is never an
    output: the run's settings would be replaced."""
    log, sidecar = tmp_path / "mine.csv", tmp_path / name
    done = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), "--out", str(log))
    assert done.returncode == 0, done.stderr  # a frame log, which export takes too
    sidecar.write_text('{"log": "mine.csv", "the run": "its settings"}')
    result = run_cli(*[a.format(name=name) for a in command], cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert f"{name}: --out: is " in result.stderr and "mine.csv's sidecar" in result.stderr
    assert sidecar.read_text() == '{"log": "mine.csv", "the run": "its settings"}'


def test_the_obvious_output_names_are_free(tmp_path: Path) -> None:
    """RUN.json is no run's sidecar: replay's summary saved there by the shell (which makes
    the file empty before replay reads its log) and replayed again, or the frames written
    there, leave the log replaying as before."""
    shutil.copy(EXAMPLES / "friend_hand_stays.csv", tmp_path / "walk.csv")
    first = run_cli("replay", "walk.csv", "--json", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    for _ in range(2):
        with (tmp_path / "walk.json").open("w") as saved:
            done = subprocess.run(
                [sys.executable, "-m", "avoidctl", "replay", "walk.csv", "--json"],
                cwd=tmp_path, stdout=saved, stderr=subprocess.PIPE, text=True, check=False,
            )  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert (tmp_path / "walk.json").read_text() == first.stdout
    done = run_cli("replay", "walk.csv", "--out", "walk.json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert run_cli("replay", "walk.csv", "--json", cwd=tmp_path).stdout == first.stdout


def test_a_run_recorded_with_the_earlier_sidecar_name_replays_from_it(tmp_path: Path) -> None:
    """A run of an earlier avoidctl has its sidecar at RUN.json: it is read as before."""
    ran = run_cli(
        "run", "--sim", "--duration", "1", "--no-live", "--log", "r.csv",
        "--set", "relationships.friend.tolerance=0.4", cwd=tmp_path,
    )  # fmt: skip
    assert ran.returncode == 0, ran.stderr
    now = run_cli("replay", "r.csv", cwd=tmp_path)
    assert "e_th 0.4," in now.stdout
    (tmp_path / "r.run.json").rename(tmp_path / "r.json")
    before = run_cli("replay", "r.csv", cwd=tmp_path)
    assert before.returncode == 0, before.stderr
    assert before.stdout == now.stdout


PIPELINES: dict[tuple[str, str, int, float, str], Pipeline] = {}
# the model's extensions (none; the approach term; it and a discharge, speeds capped low)
EXTENSIONS = {
    "paper": [],
    "approach": ["{rel}.approach_gain=0.8", "{rel}.approach_ref_cm_s=40"],
    "discharge": [
        "{rel}.approach_gain=2",
        "approach_max_cm_s=120",
        "after_avoidance={{mode: discharge, factor: 0.3}}",
    ],
}


def cached_pipeline(
    rel: str, dom: str, window: int, hold_s: float, extension: str = "paper"
) -> Pipeline:
    key = (rel, dom, window, hold_s, extension)
    if key not in PIPELINES:
        extra = [setting.format(rel=rel) for setting in EXTENSIONS[extension]]
        PIPELINES[key] = pipeline(
            rel, dom, [f"median_window={window}", f"missing_reading.hold_s={hold_s}", *extra]
        )
    return PIPELINES[key]


readings_strategy = st.lists(
    st.one_of(
        st.none(),
        st.sampled_from([0.0, 5.0, 10.0, 30.0, 60.0, 700.0, -0.0]),
        st.floats(min_value=-5, max_value=600),
    ),
    max_size=250,
)


@settings(max_examples=120, deadline=None)
@given(
    readings_strategy,
    st.sampled_from(["stranger", "acquaintance", "friend", "partner"]),
    st.sampled_from(["low", "medium", "high"]),
    st.sampled_from([1, 2, 3, 5]),
    st.sampled_from([0.0, 0.3, 1.0]),
    st.lists(st.integers(1, 60), max_size=8),
    st.sampled_from(sorted(EXTENSIONS)),
)
def test_a_log_in_blocks_gives_the_frames_of_one_at_a_time(
    readings: list[float | None],
    rel: str,
    dom: str,
    window: int,
    hold_s: float,
    sizes: list[int],
    extension: str,
) -> None:
    """Replay steps a log in blocks, the live loop one frame at a time: the same frames
    (approach speeds included), commands and final state, whatever the split, with the
    paper's model or its extensions."""
    pipe = cached_pipeline(rel, dom, window, hold_s, extension)
    state = pipe.start()
    one_by_one = []
    for raw in readings:
        state, frame, command = step_one(pipe, state, raw)
        one_by_one.append((frame, command))
    blocked, start, blocks_state = [], 0, pipe.start()
    for size in [*sizes, len(readings)]:
        block = readings[start : start + size]
        start += size
        blocks_state, frames, commands = pipe.advance(blocks_state, block)
        blocked.extend((frames.frame(i), commands.command(i)) for i in range(len(frames)))
    assert blocked == one_by_one
    assert blocks_state == state


def read_cells(path: Path) -> list[list[str]]:
    with path.open(newline="") as handle:
        return list(csv.reader(handle))[1:]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.one_of(st.none(), st.floats(allow_nan=False, allow_infinity=False)),
            st.floats(allow_nan=False, allow_infinity=False),
            st.floats(allow_nan=False, allow_infinity=False),
            st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=6, max_size=6),
        ),
        min_size=1,
        max_size=40,
    ),
    st.sampled_from(["push_away", "a,b", 'say "no"']),
)
def test_every_number_in_the_frame_log_reads_back_bit_for_bit(
    tmp_path_factory: pytest.TempPathFactory, rows: list, motion: str
) -> None:
    """Whatever the values (-0.0, 5e-324, 1e308 ...), each cell reads back as the very
    float written; a missing reading is a blank cell; a motion name with a comma or quote
    is quoted as the csv module would."""
    count = len(rows)
    frames = Frames(
        first=7,
        distance_raw_cm=np.array([np.nan if r[0] is None else r[0] for r in rows]),
        distance_cm=np.array([r[1] for r in rows]),
        n=np.array([r[2] for r in rows]),
        s=np.array([r[1] for r in rows]),
        phase=np.array([i % 4 for i in range(count)], dtype=np.int8),
        intensity=np.array([r[2] for r in rows]),
        fired=np.array([i % 4 >= 2 for i in range(count)]),
        endurance_motion="breathe",
        avoidance_motion=motion,
        approach_cm_s=np.array([r[1] for r in rows]),
        audience=np.arange(count) % 5,
        felt_phase=np.array([(i + 1) % 3 for i in range(count)], dtype=np.int8),
        felt_intensity=np.array([r[1] for r in rows]),
        felt_fired=np.array([i % 3 == 1 for i in range(count)]),
        strain=np.array([r[2] for r in rows]),
        tolerance_eff=np.array([r[1] for r in rows]),
        masked_motion="glance",
    )
    commands = Commands(np.array([r[3] for r in rows]), np.arange(1, count + 1, dtype=np.int64) % 3)
    times = np.array([r[2] for r in rows])
    path = tmp_path_factory.mktemp("log") / "frames.csv"
    with FrameWriter(path) as writer:
        writer.write(times, frames, commands)

    def same(cell: str, value: float) -> bool:
        return struct.pack("<d", float(cell)) == struct.pack("<d", value)

    cells = read_cells(path)
    assert len(cells) == count
    for i, (row, (raw, d, n, targets)) in enumerate(zip(cells, rows, strict=True)):
        assert len(row) == len(FRAME_COLUMNS) and int(row[0]) == 7 + i
        assert same(row[1], n) and same(row[3], d) and same(row[4], n) and same(row[5], d)
        assert row[2] == "" if raw is None else same(row[2], raw)
        assert row[6] == ("idle", "endurance", "avoidance", "masked")[i % 4]
        assert row[7] == ("", "breathe", motion, "glance")[i % 4]
        assert same(row[8], n) and row[9] == ("", "", "avoid", "masked")[i % 4]
        assert all(same(c, t) for c, t in zip(row[10:16], targets, strict=True))
        assert int(row[16]) == (i + 1) % 3
        assert same(row[17], d)
        assert int(row[18]) == i % 5 and row[19] == ("endurance", "avoidance", "idle")[i % 3]
        assert same(row[20], d) and same(row[21], n) and same(row[22], d)


def test_resting_frames_share_cells_only_when_equal_bit_for_bit(tmp_path: Path) -> None:
    """Frames at rest repeat their phase-to-speed cells, which are printed once for the
    run; 0.0 and -0.0 are equal but print differently, so they do not share."""
    zeros = [[0.0] * 6, [0.0] * 6, [-0.0] * 6, [-0.0] * 6, [0.0] * 6]
    count = len(zeros)
    frames = Frames(
        first=1,
        distance_raw_cm=np.full(count, 700.0),
        distance_cm=np.full(count, 700.0),
        n=np.zeros(count),
        s=np.zeros(count),
        phase=np.zeros(count, dtype=np.int8),
        intensity=np.array([0.0, 0.0, 0.0, -0.0, 0.0]),
        fired=np.zeros(count, dtype=bool),
        endurance_motion="breathe",
        avoidance_motion="push",
        approach_cm_s=np.zeros(count),
        audience=np.zeros(count, dtype=np.int64),
        felt_phase=np.zeros(count, dtype=np.int8),
        felt_intensity=np.zeros(count),
        felt_fired=np.zeros(count, dtype=bool),
        strain=np.zeros(count),
        tolerance_eff=np.full(count, 0.75),
    )
    path = tmp_path / "rest.csv"
    with FrameWriter(path) as writer:
        writer.write(
            np.arange(1, count + 1) / 10,
            frames,
            Commands(np.array(zeros), np.ones(5, dtype=np.int64)),
        )
    cells = read_cells(path)
    assert [row[10:16] for row in cells] == [["0.0"] * 6] * 2 + [["-0.0"] * 6] * 2 + [["0.0"] * 6]
    assert [row[8] for row in cells] == ["0.0", "0.0", "0.0", "-0.0", "0.0"]


def long_log(path: Path, frames: int) -> Path:
    """A hand that comes and goes for longer than one replay block."""
    rng = random.Random(4)
    d, lines = 200.0, ["distance_cm"]
    for _ in range(frames):
        d = min(max(d + rng.gauss(0, 8), 1.0), 500.0)
        lines.append("none" if rng.random() < 0.01 else f"{d:.1f}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_long_replay_writes_the_same_frames_as_short_ones(tmp_path: Path) -> None:
    """A log longer than a block is written from a second process: its frame CSV is the
    one the frames give when written here, block by block."""
    frames = BLOCK_FRAMES + 5_000
    log = long_log(tmp_path / "long.csv", frames)
    out = tmp_path / "frames.csv"
    assert run_cli("replay", str(log), "-r", "friend", "--out", str(out)).returncode == 0
    pipe = pipeline("friend", "medium")
    here = tmp_path / "here.csv"
    state = pipe.start()
    readings = read_distance_log(log).readings
    with FrameWriter(here) as writer:
        for start in range(0, frames, 10_000):
            state, block, commands = pipe.advance(state, readings[start : start + 10_000])
            times = np.arange(block.first, block.first + len(block)) / 10
            writer.write(times, block, commands)
    assert out.read_bytes() == here.read_bytes()
    assert len(read_cells(out)) == frames


@pytest.mark.parametrize("frames", [100, BLOCK_FRAMES + 10])
def test_a_full_disk_is_one_clear_line(tmp_path: Path, frames: int) -> None:
    log = long_log(tmp_path / "log.csv", frames)
    result = run_cli("replay", str(log), "--out", "/dev/full")
    assert result.returncode == 2, result.stderr
    assert "/dev/full: cannot write the frame log: No space left on device" in result.stderr
    assert "Traceback" not in result.stderr


def _as_from_a_terminal() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def test_ctrl_c_in_a_long_replay_stops_both_processes(tmp_path: Path) -> None:
    """SIGINT while a long replay computes and writes: exit 130, no traceback from either
    process, the writer process does not outlive it, and no half-written frame log is
    left, under its name or another; the file of that name from before is kept."""
    log = long_log(tmp_path / "long.csv", 30 * BLOCK_FRAMES)
    out = tmp_path / "interrupted.csv"
    out.write_text("frames of an earlier replay\n")
    # as from a terminal: Ctrl-C neither ignored nor blocked, whatever this test process
    # inherited or left behind (a child inherits both, and would never see the signal)
    here = (signal.getsignal(signal.SIGINT), signal.pthread_sigmask(signal.SIG_BLOCK, []))
    proc = subprocess.Popen(
        [sys.executable, "-m", "avoidctl", "replay", str(log), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_as_from_a_terminal,
    )
    partial = partial_path(out)
    deadline = time.monotonic() + 60
    # the writer process is well into its writing (past the replay's start-up)
    while not (partial.exists() and partial.stat().st_size > 1 << 20):
        assert time.monotonic() < deadline and proc.poll() is None, "it never wrote a block"
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, (err, "this process's SIGINT handler and mask", here)
    assert "Traceback" not in err
    time.sleep(0.2)
    left = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert str(out) not in left
    assert out.read_text() == "frames of an earlier replay\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["interrupted.csv", "long.csv"]


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.one_of(
            st.floats(min_value=-1e6, max_value=1e6).map(repr),
            st.sampled_from(["", "none", "NONE", " 12.5 ", "30", '"30"', '"4,5"']),
        ),
        max_size=30,
    ),
    st.sampled_from(["\n", "\r\n", "\r"]),
)
def test_a_one_column_log_reads_as_the_csv_module_reads_it(
    tmp_path_factory: pytest.TempPathFactory, cells: list[str], newline: str
) -> None:
    """The quick split of plain lines, or the csv module when anything is quoted: the
    same readings as csv.reader's first cells, empty lines as missing, except at the end."""
    path = tmp_path_factory.mktemp("log") / "one.csv"
    path.write_bytes(newline.join(["distance_cm", *cells, ""]).encode())
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))[1:]
    firsts = [row[0] if row else "" for row in rows]
    while firsts and not firsts[-1].strip():
        firsts.pop()
    try:
        expected = [None if c.strip().lower() in ("", "none") else float(c) for c in firsts]
    except ValueError:
        expected = None  # a cell that is no number: an error naming its line
    if not expected:
        with pytest.raises(InputError):
            list(read_distance_log(path).blocks())
        return
    assert read_distance_log(path).readings == expected


def test_a_frame_log_from_before_the_added_columns_still_reads_and_replays(
    tmp_path: Path,
) -> None:
    """A frame log without the columns added since the first ones (approach_cm_s, then
    the audience, felt and strain columns), as written before they existed, is still a
    frame log: it replays to the same frames, and a torn row in it is still found as one."""
    log = str(EXAMPLES / "approach_retreat_glitches.csv")
    new = tmp_path / "new.csv"
    assert run_cli("replay", log, "--out", str(new), "-r", "friend").returncode == 0
    with new.open(newline="") as handle:
        rows = list(csv.reader(handle))
    first = len(FRAME_COLUMNS) - len(ADDED_COLUMNS)
    assert rows[0][first:] == list(ADDED_COLUMNS) and rows[0] == list(FRAME_COLUMNS)
    old = tmp_path / "old.csv"
    with old.open("w", newline="") as handle:
        csv.writer(handle, lineterminator="\n").writerows(row[:first] for row in rows)
    again = tmp_path / "again.csv"
    assert run_cli("replay", str(old), "--out", str(again), "-r", "friend").returncode == 0
    assert again.read_bytes() == new.read_bytes()
    torn = tmp_path / "torn.csv"
    torn.write_text(old.read_text().rstrip("\n").rsplit(",", 3)[0] + "\n")
    result = run_cli("replay", str(torn), "-r", "friend")
    assert result.returncode == 2 and "torn" in result.stderr, result.stderr
    assert f"{torn}:{len(rows)}:" in result.stderr


def test_the_approach_column_is_the_speed_n_was_computed_with(tmp_path: Path) -> None:
    out = tmp_path / "frames.csv"
    log = str(EXAMPLES / "friend_hand_stays.csv")
    result = run_cli("replay", log, "--out", str(out), "--set", "friend.approach_gain=0.5")
    assert result.returncode == 0, result.stderr
    rows = list(read_frames(out))
    speeds = [float(r["approach_cm_s"]) for r in rows]
    assert speeds[0] == 0.0 and max(speeds) > 0 and min(speeds) == 0.0
    p = pipeline("friend", "medium", ["friend.approach_gain=0.5"]).params
    for r, v in zip(rows, speeds, strict=True):
        d = float(r["distance_cm"])
        static = p.a * math.exp(p.b * d) if d < p.personal_space_cm else 0.0
        assert float(r["n"]) == static * (1.0 + 0.5 * v / p.approach_ref_cm_s)


def test_a_frame_logs_torn_last_row_is_left_out_and_said(tmp_path: Path) -> None:
    """A frame log's last row without its line end was cut as it was written (its last
    cell 0.75 may be 0.7): replay and export leave it out and say so; a plain distance
    log from another tool may lack the final line end, and its last reading counts."""
    frames = tmp_path / "frames.csv"
    done = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), "--out", str(frames))
    assert done.returncode == 0, done.stderr
    whole = frames.read_bytes()
    rows_whole = whole.count(b"\n") - 1
    frames.write_bytes(whole[:-3])  # ...,0.75\n cut to ...,0.7
    note = f"frames.csv: line {rows_whole + 1}: the last row has no line end"
    replayed = run_cli("replay", "frames.csv", "--json", cwd=tmp_path)
    assert replayed.returncode == 0, replayed.stderr
    assert json.loads(replayed.stdout)["frames"] == rows_whole - 1 and note in replayed.stderr
    exported = run_cli("export", "frames.csv", "--format", "csv", "--out", "x.csv", cwd=tmp_path)
    assert exported.returncode == 0, exported.stderr
    assert note in exported.stderr
    assert (tmp_path / "x.csv").read_bytes().count(b"\n") == rows_whole  # header + whole rows
    plain = tmp_path / "plain.csv"
    plain.write_text("distance_cm\n30\n40")
    done = run_cli("replay", str(plain), "--json")
    assert json.loads(done.stdout)["frames"] == 2 and "note" not in done.stderr
