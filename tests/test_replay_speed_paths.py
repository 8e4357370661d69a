"""The quick paths of replay give what the plain ones give: the frames and the summary
with or without joint targets, a log's readings however its blank cells fall, and s
from the running product as from the frame-by-frame loop, bit for bit."""

from __future__ import annotations

import csv
import dataclasses
import math
import random
from itertools import accumulate, pairwise
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from avoidctl.analysis.replay.stepping import replay
from avoidctl.errors import InputError
from avoidctl.records.distance_log import DistanceLog, read_distance_log
from avoidctl.step.model import Frames
from avoidctl.step.recurrence import MIN_RUN, decayed_sum
from conftest import pipeline


def session_log(path: Path, frames: int, seed: int, *, times: bool) -> Path:
    """A hand lingering at spots in and out of the friend's 76 cm (dislike for a good part
    of the frames), blank and ``none`` readings in bursts, a 0 cm and a far glitch now and
    then."""
    rng = random.Random(seed)
    rows, d, spot = [], 300.0, 300.0
    for frame in range(1, frames + 1):
        if rng.random() < 0.02:
            spot = rng.uniform(5, 76) if rng.random() < 0.4 else rng.uniform(76, 400)
        d = min(max(d + 0.2 * (spot - d) + rng.gauss(0, 2), 2), 420)
        roll = rng.random()
        cell = "" if roll < 0.03 else " None" if roll < 0.04 else "0" if roll < 0.045 else None
        cell = "3312.5" if roll > 0.995 else cell
        rows.append((f"{frame / 10:.1f}", cell if cell is not None else f"{d:.1f}"))
    if times:
        text = "time_s,distance_cm\n" + "".join(f"{t},{c}\n" for t, c in rows)
    else:
        text = "distance_cm\n" + "".join(f"{c}\n" for _, c in rows[:-1]) + "12.5\n"
    path.write_text(text)
    return path


def assert_same_frames(a: Frames, b: Frames) -> None:
    """Every column equal to the bit (NaN where NaN), every other field equal."""
    for field in dataclasses.fields(Frames):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, field.name
            assert x.tobytes() == y.tobytes(), field.name
        else:
            assert x == y, field.name


PIPELINES = [
    ("friend", "high", []),
    ("stranger", "low", ["median_window=3", "missing_reading.hold_s=0"]),
    ("friend", "medium", ["after_avoidance.mode=discharge", "after_avoidance.factor=0.3"]),
    ("acquaintance", "medium", ["acquaintance.approach_gain=1"]),
]


@pytest.mark.parametrize(("relationship", "dominance", "overrides"), PIPELINES)
def test_the_model_alone_gives_the_frames_the_whole_step_gives(
    relationship: str, dominance: str, overrides: list[str], tmp_path: Path
) -> None:
    """``Step.feel`` (no motion generator, no envelope) block after block against
    ``Step.advance``: the same frames, and the targets of ``advance`` are really there."""
    pipe = pipeline(relationship, dominance, overrides)
    log = read_distance_log(session_log(tmp_path / "log.csv", 3000, seed=1, times=True))
    whole, alone = pipe.start(), pipe.start()
    avoided = 0
    for block in log.blocks(700):
        whole, frames, commands = pipe.advance(whole, block.readings)
        alone, felt = pipe.step.feel(alone, block.readings)
        assert_same_frames(frames, felt)
        assert alone.dislike == whole.dislike
        assert len(commands) == len(frames)
        avoided += int(frames.fired.sum())
    assert avoided > 0  # the log does reach the avoidances


@pytest.mark.parametrize("times", [True, False])
def test_replay_summary_is_the_same_with_or_without_a_frame_log(
    times: bool, tmp_path: Path
) -> None:
    """``replay`` without ``out`` skips the targets; with ``out`` it computes and writes
    them: the same summary (JSON) either way, and the frame log holds the targets."""
    log = read_distance_log(session_log(tmp_path / "log.csv", 2500, seed=2, times=times))
    pipe = pipeline("friend", "high")
    quick = replay(pipe, log)
    out = tmp_path / "frames.csv"
    written = replay(pipe, log, out)
    assert quick.as_json() == written.as_json()
    assert quick.avoidances and quick.frames == 2500
    with out.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2500
    assert len({row["target_j1"] for row in rows}) > 10  # the arm moved


def row_by_row(path: Path) -> list[float | None]:
    """The readings as the csv module and one float() a cell give them: the reference."""
    with path.open(newline="") as handle:
        reader = csv.reader(handle)
        names = next(reader)
        column = names.index("distance_cm")
        rows = list(reader)
    while len(names) == 1 and rows and not rows[-1]:
        rows.pop()  # empty last lines of a one-column log: no reading
    cells = [row[column] if row else "" for row in rows if row or len(names) == 1]
    return [None if c.strip().lower() in ("", "none") else float(c) for c in cells]


def block_readings(log: DistanceLog, size: int) -> list[float | None]:
    """The readings of a log's blocks of ``size``, None where missing (NaN in a block)."""
    return [None if math.isnan(r) else r for b in log.blocks(size) for r in b.readings.tolist()]


@pytest.mark.parametrize("times", [True, False])
@pytest.mark.parametrize("block", [7, 64, 1 << 16])
def test_blank_cells_in_bursts_read_as_missing_in_any_block(
    times: bool, block: int, tmp_path: Path
) -> None:
    path = session_log(tmp_path / "log.csv", 900, seed=3, times=times)
    log = read_distance_log(path)
    readings = block_readings(log, block)
    expected = row_by_row(path)
    assert readings == expected
    assert 20 < expected.count(None) < 100


def test_crlf_lines_quotes_and_extra_columns_read_as_the_csv_module_reads_them(
    tmp_path: Path,
) -> None:
    """Line ends on the last cell, a quoted cell further down (the csv module's rows from
    there on), a column more than the two read."""
    path = tmp_path / "log.csv"
    lines = [f"{i / 10:.1f},{'' if i % 5 == 0 else 40 + i},x{i}" for i in range(1, 301)]
    lines[200] = '20.1,"33.5",x201'
    path.write_bytes(("time_s,distance_cm,note\r\n" + "\r\n".join(lines) + "\r\n").encode())
    log = read_distance_log(path)
    readings = block_readings(log, 64)
    expected = [None if i % 5 == 0 else float(40 + i) for i in range(1, 301)]
    expected[200] = 33.5
    assert readings == expected
    assert [t for b in log.blocks(64) if b.times_s is not None for t in b.times_s][-1] == 30.0


@pytest.mark.parametrize(
    ("line", "cell", "field", "words"),
    [
        (3, "abc", "distance_cm", "expected a finite number"),
        (4, "nan", "distance_cm", "expected a finite number"),
        (3, "1.5,7", None, "the header names 2"),  # a field more than the header has
        (5, "", "time_s", "blank"),
    ],
)
def test_a_bad_cell_among_blank_ones_is_named_by_its_line(
    line: int, cell: str, field: str | None, words: str, tmp_path: Path
) -> None:
    rows = [["0.1", ""], ["0.2", "40"], ["0.3", ""], ["0.4", "none"], ["0.5", "41"]]
    rows += [[f"{i / 10:.1f}", "50"] for i in range(6, 200)]
    at = line - 2
    rows[at] = [rows[at][0], cell] if field != "time_s" else ["", "42"]
    text = "time_s,distance_cm\n" + "".join(",".join(r) + "\n" for r in rows)
    path = tmp_path / "log.csv"
    path.write_text(text)
    with pytest.raises(InputError) as caught:
        for _ in read_distance_log(path).blocks(64):
            pass
    problem = caught.value.problems[0]
    assert problem.line == line and problem.source == str(path)
    assert problem.field == field
    assert words in problem.message


@pytest.mark.parametrize("ending", ["\n", "\r\n", "\r"])
@pytest.mark.parametrize(("short", "long"), [(3, 9), (9, 3), (50, 51)])
def test_a_short_row_and_a_long_one_in_a_block_do_not_add_up_to_whole_rows(
    short: int, long: int, ending: str, tmp_path: Path
) -> None:
    """One row a cell short and another a cell long have, together, as many cells as whole
    rows. The cells are chosen so that columns shifted between the two would still read
    (times increasing, distances in range): only the rows' widths tell them apart, and
    the short or long row is an error at its line, as the csv module's reading says."""
    cells = [f"{k / 2:.1f}" for k in range(2, 242)]  # 1.0, 1.5, 2.0, ...: any pair reads
    widths = [2] * 120
    widths[short - 2], widths[long - 2] = 1, 3
    starts = list(accumulate(widths, initial=0))
    rows = [",".join(cells[a:b]) for a, b in pairwise(starts)]
    path = tmp_path / "log.csv"
    path.write_bytes(("time_s,distance_cm" + ending + ending.join(rows) + ending).encode())
    with pytest.raises(InputError) as caught:
        for _ in read_distance_log(path).blocks(64):
            pass
    assert caught.value.problems[0].line == min(short, long)


def plain(n: list[float], decay: float, initial: float) -> list[float]:
    return list(accumulate(n, lambda s, x: x + decay * s, initial=initial))[1:]


values = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6)
runs = st.lists(
    st.tuples(st.sampled_from([0.0, -0.0, 1.0]), st.integers(1, 3 * MIN_RUN), values), max_size=8
)


@given(
    runs=runs,
    decay=st.floats(min_value=-1.5, max_value=1.5),
    initial=values,
)
def test_decayed_sum_is_the_loop_bit_for_bit(
    runs: list[tuple[float, int, float]], decay: float, initial: float
) -> None:
    """Runs of +0.0 (the running product), of -0.0 and of other numbers (the loop), of any
    length around MIN_RUN: the very values, compared as bits, so -0.0 and 0.0 differ."""
    n: list[float] = []
    for kind, length, value in runs:
        n += [kind * value if kind == 1.0 else kind] * length
    got = decayed_sum(np.array(n), decay, initial)
    expected = np.array(plain(n, decay, initial))
    assert got.dtype == np.float64 and got.shape == (len(n),)
    assert got.view(np.int64).tolist() == expected.view(np.int64).tolist()


def test_decayed_sum_of_a_session_continues_from_any_cut() -> None:
    """Block after block, each from the last value of the one before: the whole."""
    rng = np.random.default_rng(4)
    n = np.where(rng.random(5000) < 0.3, rng.random(5000), 0.0)
    n[1000:1800] = 0.0
    whole = decayed_sum(n, 0.7, 0.25)
    assert whole.tolist() == plain(n.tolist(), 0.7, 0.25)
    carry, parts = 0.25, []
    for cut in np.split(n, [37, 1000, 1001, 2600]):
        parts.append(decayed_sum(cut, 0.7, carry))
        carry = float(parts[-1][-1]) if len(cut) else carry
    assert np.concatenate(parts).tolist() == whole.tolist()
