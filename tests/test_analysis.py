"""Figures, comparisons and sweeps: figure objects, and exact agreement with replay."""

from __future__ import annotations

import csv
import dataclasses
import functools
import itertools
import json
import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avoidctl.analysis.replay.stepping import replay, trace
from avoidctl.analysis.sweep.budget import CHUNK_BYTES, RESERVE_BYTES, held_bytes
from avoidctl.analysis.sweep.figures import avoidance_frames
from avoidctl.analysis.sweep.grid import SweepParam, build_grid, parse_param
from avoidctl.analysis.sweep.simulate import run_sweep
from avoidctl.config.pipeline import Pipeline, load
from avoidctl.records.distance_log import DistanceLog, read_distance_log
from avoidctl.step.animate import Avoidance
from avoidctl.step.names import Dominance, RelationshipName
from conftest import DEFAULT_PROFILE, EXAMPLES, pipeline, run_cli

STATS = ("first_avoid_frame", "avoid_count", "mean_intensity", "endurance_share")


def walk_log(path: Path, frames: int, seed: int) -> Path:
    """A person wandering near the sensor, with blanks and glitches."""
    rng = random.Random(seed)
    d = rng.uniform(20, 300)
    lines = ["distance_cm"]
    for _ in range(frames):
        d = min(max(d + rng.gauss(0, 8), 1), 460)
        roll = rng.random()
        lines.append(
            "" if roll < 0.02 else "0" if roll < 0.03 else "3312.5" if roll < 0.04 else f"{d:.2f}"
        )
    path.write_text("\n".join(lines) + "\n")
    return path


SWEEP_PARAMS = [
    "decay=0.5:0.9:0.1",
    "friend.tolerance=0.5:1.2:0.35",
    "friend.max_dislike=1.5,3",
    "friend.b=-0.03:-0.01:0.01",
    "friend.speed_gain=0.5,1.5",
    "median_window=1,3",
    "missing_reading.hold_s=0,0.5",
]


def assert_sampled_rows_are_replays(
    rows: list[dict[str, Any]],
    params: list[SweepParam],
    logs: list[DistanceLog],
    profile: Path,
    samples: int,
    seed: int,
) -> None:
    """``samples`` rows, drawn with ``seed``, hold exactly the figures replay gives with
    their values set on ``profile`` (friend, high Dominance)."""
    by_log = {str(log.path): log for log in logs}
    for row in random.Random(seed).sample(rows, samples):
        overrides = [f"{p.key}={row[p.key]}" for p in params]
        pipe = Pipeline.build(
            load(str(profile), overrides), RelationshipName.friend, Dominance.high
        )
        stats = replay(pipe, by_log[row["log"]]).stats()
        assert {k: row[k] for k in STATS} == {k: stats[k] for k in STATS}, overrides


def test_sweep_agrees_exactly_with_replay_on_random_samples(tmp_path: Path) -> None:
    logs = [read_distance_log(walk_log(tmp_path / f"walk{i}.csv", 1500, seed=i)) for i in range(2)]
    setup = load(str(DEFAULT_PROFILE))
    params = [parse_param(spec) for spec in SWEEP_PARAMS]
    grid = build_grid(setup, params, RelationshipName.friend, Dominance.high)
    rows = list(run_sweep(grid, logs))
    assert len(rows) == 2 * 5 * 3 * 2 * 3 * 2 * 2 * 2
    assert any(r["avoid_count"] > 3 for r in rows) and any(r["avoid_count"] == 0 for r in rows)
    assert_sampled_rows_are_replays(rows, params, logs, DEFAULT_PROFILE, 40, seed=3)


def test_sweep_cli_row_equals_replay_cli_json(tmp_path: Path) -> None:
    log = walk_log(tmp_path / "walk.csv", 600, seed=11)
    out = tmp_path / "results.csv"
    result = run_cli(
        "sweep",
        str(log),
        "-r",
        "acquaintance",
        "--param",
        "acquaintance.tolerance=1.2:2.0:0.4",
        "--param",
        "decay=0.6,0.8",
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    assert [r["acquaintance.tolerance"] for r in rows] == ["1.2", "1.2", "1.6", "1.6", "2", "2"]
    assert list(rows[0]) == ["acquaintance.tolerance", "decay", "log", *STATS]
    for row in rows:
        replayed = json.loads(
            run_cli(
                "replay",
                str(log),
                "-r",
                "acquaintance",
                "--json",
                "--set",
                f"acquaintance.tolerance={row['acquaintance.tolerance']}",
                "--set",
                f"decay={row['decay']}",
            ).stdout
        )
        assert row["first_avoid_frame"] == (
            "" if replayed["first_avoid_frame"] is None else str(replayed["first_avoid_frame"])
        )
        assert int(row["avoid_count"]) == replayed["avoid_count"]
        assert (float(row["mean_intensity"]) if row["mean_intensity"] else None) == replayed[
            "mean_intensity"
        ]
        assert float(row["endurance_share"]) == replayed["endurance_share"]


@functools.cache
def _avoidance(dom: str) -> Avoidance:
    return pipeline("friend", dom).animator.avoidance


@settings(max_examples=300)
@given(
    st.floats(min_value=0, max_value=3),
    st.sampled_from(["low", "medium", "high"]),
    st.floats(0.1, 3),
)
def test_vector_avoidance_frames_equals_the_scalar_one(
    intensity: float, dom: str, gain: float
) -> None:
    # the relationship's speed_gain goes into the avoidance as it is (config.pipeline's
    # avoidance_of): set on the Dominance's own, as a profile with that gain would give it
    av = dataclasses.replace(_avoidance(dom), speed_gain=gain)
    vector = avoidance_frames(
        np.array([float(av.speed_min)]),
        np.array([float(av.speed_max)]),
        np.array([av.speed_gain]),
        np.array([float(av.speed_cap)]),
        np.array([av.curve.end_s + av.return_s]),
        np.array([intensity]),
    )
    assert int(vector[0]) == av.frames(intensity)


@pytest.mark.parametrize(
    ("spec", "values"),
    [
        ("decay=0.5:0.7:0.1", ["0.5", "0.6", "0.7"]),
        ("decay=0.5:0.75:0.1", ["0.5", "0.6", "0.7"]),
        ("friend.tolerance=0.1:0.3:0.1", ["0.1", "0.2", "0.3"]),
        ("median_window=1:5:2", ["1", "3", "5"]),
        ("decay=0.6,0.8", ["0.6", "0.8"]),
        ("decay=0.7", ["0.7"]),
    ],
)
def test_param_ranges_include_stop_when_a_step_lands_on_it(spec: str, values: list[str]) -> None:
    assert parse_param(spec).texts == values


@pytest.mark.parametrize(
    ("param", "words"),
    [
        ("friend.tolerance=2:1:0.1", ["STOP 1 is below START 2"]),
        ("friend.tolerance=1:2:0", ["STEP must be a positive"]),
        ("friend.tolerance=a:b:c", ["finite numbers"]),
        ("friend.tolernace=1:2:0.5", ["relationships.friend.tolernace", "unknown key"]),
        ("decay=0.5:1.2:0.35", ["decay=1.2", "not a valid profile", "less than 1"]),
        ("nokey", ["expected KEY=START:STOP:STEP"]),
    ],
)
def test_bad_sweep_params_exit_2(param: str, words: list[str]) -> None:
    result = run_cli(
        "sweep", str(EXAMPLES / "friend_hand_stays.csv"), "-r", "friend", "--param", param
    )
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    for word in words:
        assert word in result.stderr, result.stderr


def test_sweep_json_gives_numbers_and_a_key_is_swept_once() -> None:
    log = str(EXAMPLES / "friend_hand_stays.csv")
    result = run_cli(
        "sweep", log, "-r", "friend", "--param", "decay=0.5,0.6", "--param", "friend.tolerance=0.7"
    )
    assert result.returncode == 0, result.stderr
    rows = json.loads(
        run_cli("sweep", log, "-r", "friend", "--param", "decay=0.5,0.6", "--json").stdout
    )
    assert [row["decay"] for row in rows] == [0.5, 0.6]
    twice = run_cli(
        "sweep", log, "-r", "friend", "--param", "decay=0.5:0.9:0.2", "--param", "decay=0.6,0.7"
    )
    assert twice.returncode == 2 and "--param decay is given more than once" in twice.stderr


def centres(edges: Any) -> list[float]:
    return [(a + b) / 2 for a, b in itertools.pairwise(edges)]


def test_sweep_heatmap_needs_two_params_and_draws_the_grid(tmp_path: Path) -> None:
    log = str(EXAMPLES / "friend_hand_stays.csv")
    one = run_cli(
        "sweep",
        log,
        "-r",
        "friend",
        "--param",
        "decay=0.5:0.9:0.1",
        "--plot",
        str(tmp_path / "h.png"),
    )
    assert one.returncode == 2 and "exactly two --param" in one.stderr
    from avoidctl.analysis.figures.heatmap import heatmap_figure

    setup = load(str(DEFAULT_PROFILE))
    logs = [read_distance_log(Path(log))]

    def heatmap(x: str, y: str, metric: str) -> Any:
        grid = build_grid(setup, [parse_param(x), parse_param(y)], RelationshipName.friend, None)
        rows = list(run_sweep(grid, logs))
        return heatmap_figure(rows, x.partition("=")[0], y.partition("=")[0], metric)

    ax = heatmap("decay=0.5:0.9:0.1", "friend.tolerance=0.5:1:0.25", "first_avoid_frame").axes[0]
    mesh = ax.collections[0]
    assert mesh.get_array().shape == (3, 5)
    assert ax.get_xlabel() == "decay" and ax.get_ylabel() == "friend.tolerance"
    # every swept value is a tick, at the centre of its cell
    edges = mesh.get_coordinates()
    assert centres(edges[0, :, 0]) == pytest.approx([0.5, 0.6, 0.7, 0.8, 0.9])
    assert centres(edges[:, 0, 1]) == pytest.approx([0.5, 0.75, 1.0])
    assert list(ax.get_xticks()) == pytest.approx([0.5, 0.6, 0.7, 0.8, 0.9])
    uneven = heatmap("decay=0.5,0.6,0.9", "friend.tolerance=0.7", "avoid_count").axes[0]
    edges = uneven.collections[0].get_coordinates()
    assert list(edges[0, :, 0]) == pytest.approx([0.45, 0.55, 0.75, 1.05])  # halfway
    assert list(uneven.get_xticks()) == pytest.approx([0.5, 0.6, 0.9])
    out = tmp_path / "heat.png"
    two = run_cli(
        "sweep",
        log,
        "-r",
        "friend",
        "--param",
        "decay=0.5:0.9:0.1",
        "--param",
        "friend.tolerance=0.5:1:0.25",
        "--plot",
        str(out),
        "--json",
    )
    assert two.returncode == 0 and out.read_bytes().startswith(b"\x89PNG")
    assert len(json.loads(two.stdout)) == 15


def test_dislike_figure_has_the_papers_artists() -> None:
    from avoidctl.analysis.figures.dislike import dislike_figure

    log = read_distance_log(EXAMPLES / "friend_hand_stays.csv")
    summary, frames = trace(pipeline("friend", "high"), log, "x")
    fig = dislike_figure(frames, "profile default, friend, Dominance high")
    ax_d, _ax_n, ax_s = fig.axes[:3]
    assert ax_d.get_ylabel() == "distance (cm)" and ax_s.get_xlabel() == "time (s)"
    labels = [line.get_label() for line in ax_s.get_lines()]
    assert (
        "$e_{th}$ (tolerance)" in labels
        and "$e_{max}$" in labels
        and "accumulated dislike $s_t$" in labels
    )
    markers = next(line for line in ax_s.get_lines() if line.get_label() == "avoidance")
    assert len(markers.get_xdata()) == len(summary.avoidances) == 2
    notes = [t.get_text() for t in ax_s.texts]
    assert notes == [f"strike {a.intensity:.2f}" for a in summary.avoidances]
    assert ax_s.collections, "endurance is shaded"
    assert "friend" in fig.get_suptitle() and "high" in fig.get_suptitle()


def test_curves_figure_shows_zones_cutoffs_and_range(tmp_path: Path) -> None:
    out = tmp_path / "curves.svg"
    result = run_cli("profiles", "curves", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert b"<svg" in out.read_bytes()[:2000]
    from avoidctl.analysis.figures.curves import curves_figure

    fig = curves_figure(
        [("friend", 0.5, -0.02, 76.0), ("partner", 0.4, -0.06, 46.0)], (2, 450), "t"
    )
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert {"intimate", "personal", "social", "public"} <= set(texts)
    assert any("sensor's range" in t for t in texts)
    curve = next(line for line in ax.get_lines() if line.get_label().startswith("friend"))
    xs, ys = curve.get_xdata(), curve.get_ydata()
    assert ys[list(xs).index(75.5)] > 0 and ys[list(xs).index(76.0)] == 0
    assert ax.get_xlabel() == "distance $d$ (cm)"


def test_compare_relationships_table_json_and_plot(tmp_path: Path) -> None:
    log = EXAMPLES / "approach_retreat_glitches.csv"
    out = tmp_path / "cmp.png"
    result = run_cli(
        "replay", str(log), "--compare", "relationship", "-d", "low", "--json", "--plot", str(out)
    )
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    assert [r["setting"] for r in rows] == ["stranger", "acquaintance", "friend", "partner"]
    for r in rows:
        single = json.loads(
            run_cli("replay", str(log), "-r", r["setting"], "-d", "low", "--json").stdout
        )
        assert {k: r[k] for k in STATS} == {k: single[k] for k in STATS}
    assert out.read_bytes().startswith(b"\x89PNG")
    text = run_cli("replay", str(log), "--compare", "dominance", "-r", "friend")
    assert text.returncode == 0 and "low" in text.stdout and "endurance share" in text.stdout


def test_compare_profiles(tmp_path: Path) -> None:
    mine = tmp_path / "patient.yaml"
    mine.write_text(
        DEFAULT_PROFILE.read_text().replace("    tolerance: 0.75 ", "    tolerance: 2.0  ", 1)
    )
    result = run_cli(
        "replay",
        str(EXAMPLES / "friend_hand_stays.csv"),
        "--compare-profiles",
        f"default,{mine}",
        "--json",
    )
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    assert rows[0]["avoid_count"] > 0 and rows[1]["avoid_count"] == 0


def test_compare_figure_overlays_each_setting() -> None:
    from avoidctl.analysis.figures.dislike import compare_figure

    log = read_distance_log(EXAMPLES / "friend_hand_stays.csv")
    traces = [trace(pipeline(r, "high"), log, r)[1] for r in ("friend", "acquaintance")]
    fig = compare_figure(traces, "t")
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert "friend: $s_t$" in labels and "acquaintance: $s_t$" in labels


def test_replay_plot_cli(tmp_path: Path) -> None:
    out = tmp_path / "fig.pdf"
    result = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), "--plot", str(out))
    assert result.returncode == 0 and out.read_bytes().startswith(b"%PDF")
    bad = run_cli(
        "replay", str(EXAMPLES / "friend_hand_stays.csv"), "--plot", str(tmp_path / "fig.jpg")
    )
    assert bad.returncode == 2 and ".png" in bad.stderr


def test_sweep_in_small_blocks_and_chunks_gives_the_same_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The log read 64 rows at a time and the combinations computed a few at a time (a
    tight memory budget) give every row as one block and one chunk do."""
    import avoidctl.records.distance_log as distance_log

    logs = [read_distance_log(walk_log(tmp_path / f"walk{i}.csv", 1500, seed=i)) for i in range(2)]
    setup = load(str(DEFAULT_PROFILE))
    params = [parse_param(spec) for spec in SWEEP_PARAMS]
    grid = build_grid(setup, params, RelationshipName.friend, Dominance.high)
    whole = list(run_sweep(grid, logs))
    monkeypatch.setattr(distance_log, "BLOCK_ROWS", 64)
    chunks: list[int] = []
    held = held_bytes(grid.count, grid.bytes_per_combination, 1) + RESERVE_BYTES  # always
    tight = (held + 20 * CHUNK_BYTES) / 2**20  # and room for a few more at a time
    pieces = list(run_sweep(grid, logs, budget_mb=tight, progress=chunks.append))
    assert pieces == whole
    # each of the 4 groups (median window x hold) has 360 combinations: they went in
    # chunks of at most 20, 64 frames at a time
    assert max(chunks) <= 64 * 20
    assert sum(chunks) == 2 * 1500 * grid.count  # and every frame of each was counted


@pytest.mark.parametrize("pieces", [2, 3])
def test_the_workers_pieces_are_even_whole_series_from_across_the_grid(pieces: int) -> None:
    """A grid cut for ``pieces`` workers: every combination in one piece, in the grid's
    order; each series (the combinations of one decay, which share their s) in one piece
    while there are enough of them; as many in each piece, within a series; and each
    piece's decays from low to high alike, as the walk's work grows with s. One series
    alone is cut through, as evenly as its blocks."""
    from avoidctl.analysis.sweep.simulate import DEALT, _pieces

    setup = load(str(DEFAULT_PROFILE))
    tolerances = SweepParam("friend.tolerance", [f"{0.5 + 0.01 * i:.2f}" for i in range(100)])
    decays = SweepParam("decay", [f"{0.5 + 0.005 * i:.3f}" for i in range(40)])
    grid = build_grid(setup, [tolerances, decays], RelationshipName.friend, Dominance.high)
    cut = _pieces(grid, pieces)
    assert len(cut) == pieces
    assert sorted(np.concatenate(cut).tolist()) == list(range(grid.count))
    assert all((np.diff(part) > 0).all() for part in cut)
    decay = grid.columns["decay"]
    owner = {d: {k for k, part in enumerate(cut) if (decay[part] == d).any()} for d in decay}
    assert all(len(holders) == 1 for holders in owner.values())
    sizes = [len(part) for part in cut]
    assert max(sizes) - min(sizes) <= 100
    means = [float(decay[part].mean()) for part in cut]
    assert max(means) - min(means) < 0.1 * (decay.max() - decay.min()), means
    alone = build_grid(setup, [tolerances], RelationshipName.friend, Dominance.high)
    cut = _pieces(alone, pieces)
    assert sorted(np.concatenate(cut).tolist()) == list(range(100))
    sizes = [len(part) for part in cut]
    assert max(sizes) - min(sizes) <= -(-100 // (pieces * DEALT))  # a block of the cut


EXTENDED_PARAMS = [
    "friend.approach_gain=0:1:0.5",
    "friend.approach_ref_cm_s=50,150",
    "approach_max_cm_s=100,300",
    "decay=0.7,0.9",
    "friend.tolerance=0.5,1.2",
    "median_window=1,3",
]


@pytest.mark.parametrize("after", ["refire", "discharge"])
def test_sweep_with_the_approach_term_and_a_discharge_agrees_exactly_with_replay(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, after: str
) -> None:
    """n times the approach factor, s discharged where an avoidance fires: the same
    figures as replay, bit for bit, and the same in small blocks and chunks."""
    import avoidctl.records.distance_log as distance_log

    logs = [read_distance_log(walk_log(tmp_path / f"walk{i}.csv", 1500, seed=i)) for i in range(2)]
    profile = tmp_path / "profile.yaml"
    text = DEFAULT_PROFILE.read_text(encoding="utf-8")
    if after == "discharge":  # the factor is swept; its mode must be in the profile
        text += "after_avoidance: {mode: discharge, factor: 0.5}\n"
    profile.write_text(text, encoding="utf-8")
    specs = EXTENDED_PARAMS + ["after_avoidance.factor=0,0.3,0.9"] * (after == "discharge")
    params = [parse_param(spec) for spec in specs]
    grid = build_grid(load(str(profile)), params, RelationshipName.friend, Dominance.high)
    assert ("discharge" in grid.columns) == (after == "discharge")
    assert "approach_gain" in grid.columns
    rows = list(run_sweep(grid, logs))
    assert len(rows) == 2 * grid.count
    counts = {}
    for row in rows:
        key = tuple(row[p.key] for p in params if p.key != "friend.approach_gain")
        counts.setdefault(key, {})[row["friend.approach_gain"], row["log"]] = row["avoid_count"]
    assert any(c["1", log] > c["0", log] for c in counts.values() for (_, log) in c)
    assert_sampled_rows_are_replays(rows, params, logs, profile, 30, seed=5)
    monkeypatch.setattr(distance_log, "BLOCK_ROWS", 64)
    held = held_bytes(grid.count, grid.bytes_per_combination, 1) + RESERVE_BYTES
    tight = (held + 8 * CHUNK_BYTES) / 2**20
    assert list(run_sweep(grid, logs, budget_mb=tight)) == rows


def test_sweep_of_the_approach_gain_on_the_command_line_equals_replay(tmp_path: Path) -> None:
    log = walk_log(tmp_path / "walk.csv", 600, seed=12)
    sweep = run_cli(
        "sweep", str(log), "-r", "friend", "--param", "friend.approach_gain=0:1:0.5", "--json"
    )
    assert sweep.returncode == 0, sweep.stderr
    rows = json.loads(sweep.stdout)
    assert [row["friend.approach_gain"] for row in rows] == [0, 0.5, 1]
    for row in rows:
        setting = f"friend.approach_gain={row['friend.approach_gain']}"
        replayed = json.loads(
            run_cli("replay", str(log), "-r", "friend", "--json", "--set", setting).stdout
        )
        assert {k: row[k] for k in STATS} == {k: replayed[k] for k in STATS}
    assert rows[2]["avoid_count"] >= rows[0]["avoid_count"]


@pytest.mark.parametrize("specs", [SWEEP_PARAMS, EXTENDED_PARAMS], ids=["plain", "approach"])
def test_the_refire_walk_in_short_stretches_equals_the_frame_by_frame_step(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, specs: list[str]
) -> None:
    """The walk (s a series at a time, only the fires visited) cut into stretches of a
    few frames, so that s, avoidances and their crossings carry over every edge, gives the
    rows, the first avoidances with their crossings and the progress of the step that
    visits every frame."""
    from avoidctl.analysis.sweep import simulate, walk

    logs = [read_distance_log(walk_log(tmp_path / f"walk{i}.csv", 1500, seed=i)) for i in range(2)]
    grid = build_grid(
        load(str(DEFAULT_PROFILE)),
        [parse_param(spec) for spec in specs],
        RelationshipName.friend,
        Dominance.high,
    )

    def swept() -> tuple[list[dict[str, Any]], list[tuple[np.ndarray, np.ndarray]], list[int]]:
        told: list[int] = []
        rows = list(run_sweep(grid, logs, progress=told.append))
        return rows, list(simulate.first_avoidances(grid, logs)), told

    walked: list[int] = []
    real = walk.refire_walk

    def counted(*args: Any) -> bool:
        walked.append(real(*args))
        return walked[-1]

    monkeypatch.setattr(simulate, "refire_walk", counted)
    monkeypatch.setattr(walk, "LEAST_SPAN", 1)
    monkeypatch.setattr(walk, "WALK_BYTES", 30_000)  # stretches of 2 to 23 frames
    rows, firsts, told = swept()
    assert walked and all(walked)
    monkeypatch.setattr(simulate, "refire_walk", lambda *args: False)
    step_rows, step_firsts, step_told = swept()
    assert rows == step_rows
    assert any(r["avoid_count"] > 3 for r in rows) and any(r["endurance_share"] for r in rows)
    for (first, fraction), (step_first, step_fraction) in zip(firsts, step_firsts, strict=True):
        assert np.array_equal(first, step_first) and np.array_equal(fraction, step_fraction)
        assert first.any()
    assert sum(told) == sum(step_told) == 2 * 1500 * grid.count


@pytest.mark.parametrize("crossing", [False, True], ids=["sweep", "fit"])
def test_the_walk_and_the_step_agree_where_s_equals_a_tolerance_or_floor(crossing: bool) -> None:
    """With no decay s is n itself, so s equals the tolerances and idle floors exactly on
    some frames: neither fires nor endures there, in the walk as in the step."""
    from avoidctl.analysis.sweep import simulate, walk
    from avoidctl.analysis.sweep.figures import Figures, Lookup

    n = np.array([1.0, 0.5, 2.0, 1.0, 1.0, 3.0, 0.5, 0.25, 1.0, 2.0, 0.0, 1.5, 1.0, 0.5])
    count = 3
    cols = {
        "decay": np.zeros(count),
        "tolerance": np.array([1.0, 0.5, 2.0]),
        "idle_floor": np.array([0.5, 0.25, 1.0]),
        "max_dislike": np.full(count, 3.0),
        "speed_min": np.full(count, 10.0),
        "speed_max": np.full(count, 100.0),
        "speed_gain": np.ones(count),
        "speed_cap": np.full(count, 100.0),
        "total_s": np.full(count, 0.15),
    }
    idx = np.arange(count)
    lookup = Lookup(np.arange(len(n)), n[:, None], n, np.zeros(count, dtype=np.int64), n * 0)
    stepped, walked = Figures(count, crossing), Figures(count, crossing)
    simulate._step(stepped, cols, idx, lookup, 0, None)
    assert walk.refire_walk(walked, cols, idx, lookup, 0, None, room=1e6)
    assert stepped.first.tolist() == walked.first.tolist() == [3, 1, 6]
    if crossing:
        assert np.array_equal(stepped.fraction, walked.fraction)  # type: ignore[arg-type]
    else:
        assert stepped.avoid_count.tolist() == walked.avoid_count.tolist()
        assert stepped.endurance.tolist() == walked.endurance.tolist()
        assert np.array_equal(stepped.intensity_sum, walked.intensity_sum)
