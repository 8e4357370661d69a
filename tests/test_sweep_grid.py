"""A sweep's grid as a user meets it: every combination checked before any frame is
computed, limits that say what each --param contributes, a progress bar only on a
terminal, and results that are whole or not there."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from conftest import EXAMPLES, REPO, run_cli

LOG = str(EXAMPLES / "friend_hand_stays.csv")


def test_too_many_combinations_says_what_each_param_gives() -> None:
    result = run_cli(
        "sweep", LOG, "-r", "friend",
        "--param", "decay=0.5:0.99:0.001",  # 491 values
        "--param", "friend.tolerance=0.5:1.5:0.0005",  # 2001
        "--param", "median_window=1,3",
    )  # fmt: skip
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "1,964,982 combinations is more than 1,000,000" in result.stderr, result.stderr
    assert "491 (decay) x 2,001 (friend.tolerance) x 2 (median_window)" in result.stderr


def test_a_combination_invalid_only_together_is_found_before_the_log_is_read(
    tmp_path: Path,
) -> None:
    """The log's last line is broken: had any frame been computed, that would be the
    error; the combination is, and no results file is left."""
    log = tmp_path / "log.csv"
    log.write_text("distance_cm\n" + "30\n" * 500 + "thirty\n")
    out = tmp_path / "results.csv"
    result = run_cli(
        "sweep", str(log), "-r", "friend", "--out", str(out),
        "--param", "friend.tolerance=0.8,2.5", "--param", "friend.max_dislike=2,3",
    )  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert (
        "the combination friend.tolerance=2.5 friend.max_dislike=2 is not a valid profile"
        in result.stderr
    )
    assert "must be greater than tolerance" in result.stderr and "line" not in result.stderr
    assert list(tmp_path.iterdir()) == [log]


def test_a_value_out_of_range_on_its_own_is_named_as_a_value() -> None:
    result = run_cli(
        "sweep", LOG, "-r", "friend",
        "--param", "friend.tolerance=0.5:1:0.1", "--param", "decay=0.5,1.5",
    )  # fmt: skip
    assert result.returncode == 2
    assert "the value decay=1.5 is not a valid profile" in result.stderr, result.stderr


def test_a_log_broken_at_its_end_leaves_no_results_file(tmp_path: Path) -> None:
    log = tmp_path / "log.csv"
    log.write_text("distance_cm\n" + "30\n" * 70_000 + "thirty\n")  # past the first block
    out = tmp_path / "results.csv"
    result = run_cli(
        "sweep", LOG, str(log), "-r", "friend", "--out", str(out), "--param", "decay=0.5,0.6"
    )
    assert result.returncode == 2 and f"{log}:70002" in result.stderr, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


def test_memory_budget_too_small_for_the_combinations_says_so() -> None:
    grid = ["--param", "decay=0.5:0.99:0.001", "--param", "friend.tolerance=0.5:1.5:0.0005"]
    result = run_cli("sweep", LOG, "-r", "friend", "--memory-budget", "64", *grid, "--workers", "1")
    assert result.returncode == 2, result.stderr
    assert "982,491 combinations need about 357 MB" in result.stderr
    assert "--memory-budget is 64 MB" in result.stderr
    low = run_cli("sweep", LOG, "-r", "friend", "--memory-budget", "8", "--param", "decay=0.5")
    assert low.returncode == 2 and "--memory-budget" in low.stderr


def sweep_on_a_terminal(*extra: str) -> tuple[str, bytes]:
    """(stdout, what the terminal on stderr showed) of a sweep of 40,000 combinations."""
    controller, terminal = pty.openpty()
    env = {**os.environ, "COLUMNS": "100", "AVOIDCTL_CONFIG_DIR": str(REPO / ".no-config")}
    env.pop("NO_COLOR", None)
    process = subprocess.Popen(
        [sys.executable, "-m", "avoidctl", "sweep", LOG, "-r", "friend",
         "--param", "decay=0.5:0.699:0.001", "--param", "friend.tolerance=0.5:0.699:0.001",
         *extra],
        stdout=subprocess.PIPE, stderr=terminal, env=env,
    )  # fmt: skip
    os.close(terminal)
    shown = bytearray()

    def read_terminal() -> None:
        while True:
            try:
                chunk = os.read(controller, 1 << 16)
            except OSError:  # the process is gone and its end of the terminal closed
                return
            if not chunk:
                return
            shown.extend(chunk)

    reader = threading.Thread(target=read_terminal)
    reader.start()
    stdout = process.stdout.read() if process.stdout else b""
    reader.join()
    os.close(controller)
    assert process.wait() == 0, bytes(shown)
    return stdout.decode(), bytes(shown)


def test_a_progress_bar_with_the_time_left_shows_on_a_terminal_only() -> None:
    stdout, shown = sweep_on_a_terminal()
    assert stdout.startswith("decay,friend.tolerance,log,first_avoid_frame")
    assert stdout.count("\n") == 40_001  # the rows alone: the bar went to the terminal
    assert b"checking combinations" in shown or b"sweeping 40,000 combinations" in shown
    assert b"-:--:--" in shown or b"0:00:" in shown  # the time left
    json_out, quiet = sweep_on_a_terminal("--json")
    assert json_out.startswith("[{") and b"combinations" not in quiet


def test_metric_is_a_choice_of_the_rows_figures(tmp_path: Path) -> None:
    from avoidctl.analysis.sweep.grid import build_grid, parse_param
    from avoidctl.analysis.sweep.simulate import run_sweep
    from avoidctl.cli.sweep import Metric
    from avoidctl.config.pipeline import load
    from avoidctl.records.distance_log import read_distance_log
    from avoidctl.step.names import RelationshipName

    grid = build_grid(load("default"), [parse_param("decay=0.7")], RelationshipName.friend, None)
    row = next(run_sweep(grid, [read_distance_log(Path(LOG))]))
    assert [m.value for m in Metric] == list(row)[2:]  # after the value and the log
    shown = run_cli("sweep", "--help")
    assert "--metric first_avoid_frame|avoid_count|mean_intensity|endurance_share" in shown.stdout
    grid_args = ["--param", "decay=0.5,0.6", "--param", "friend.tolerance=0.7,0.8"]
    plot = tmp_path / "h.png"
    upper = run_cli(
        "sweep", LOG, "-r", "friend", *grid_args, "--plot", str(plot), "--metric", "AVOID_COUNT"
    )
    assert upper.returncode == 0 and plot.exists(), upper.stderr
    typo = run_cli(
        "sweep", LOG, "-r", "friend", *grid_args, "--plot", str(plot), "--metric", "avoid_cnt"
    )
    assert typo.returncode == 2 and "did you mean 'avoid_count'?" in typo.stderr


def test_set_and_param_together_are_both_applied() -> None:
    """--set holds for every combination, the --param values go on top: each row is what
    replay with both gives (the --set used to be dropped once a --param was given)."""
    import json

    sweep = run_cli(
        "sweep", LOG, "-r", "friend", "--set", "friend.tolerance=2.0",
        "--param", "decay=0.6,0.7", "--json",
    )  # fmt: skip
    assert sweep.returncode == 0, sweep.stderr
    for row in json.loads(sweep.stdout):
        replay = run_cli(
            "replay", LOG, "-r", "friend", "--json",
            "--set", "friend.tolerance=2.0", "--set", f"decay={row['decay']}",
        )  # fmt: skip
        assert row["avoid_count"] == json.loads(replay.stdout)["avoid_count"]
    rows = json.loads(sweep.stdout)
    plain = json.loads(
        run_cli("sweep", LOG, "-r", "friend", "--param", "decay=0.7", "--json").stdout
    )
    assert rows[1]["avoid_count"] != plain[0]["avoid_count"]  # the --set does change it


def test_out_to_a_path_that_is_not_a_file_writes_through_it(tmp_path: Path) -> None:
    """--out /dev/stdout (or a pipe) is written as it is: a NAME.partial beside it would be
    renamed onto it, replacing the device's link with a file."""
    fifo = tmp_path / "rows"
    os.mkfifo(fifo)
    got: list[str] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()), daemon=True)
    reader.start()
    result = run_cli("sweep", LOG, "-r", "friend", "--param", "decay=0.6,0.7", "--out", str(fifo))
    reader.join(timeout=60)  # a sweep that never opened the pipe leaves the reader waiting
    assert result.returncode == 0, result.stderr
    assert got and got[0].startswith("decay,log,") and got[0].count("\n") == 3
    assert fifo.is_fifo() and sorted(p.name for p in tmp_path.iterdir()) == ["rows"]


@pytest.mark.parametrize(
    ("base", "specs"),
    [
        ([], ["friend.tolerance=0.5:1.5:0.25", "decay=0.5,0.7,0.9"]),
        (
            [],
            [
                "friend.speed_gain=0.5,1,2",
                "friend.personal_space_cm=40,76",
                "friend.approach_gain=0,1",
            ],
        ),
        (
            [],
            [
                "stranger.tolerance=2,2.4",
                "relationships.friend.max_dislike=2,3",
                "idle_floor=0,0.1",
            ],
        ),
        ([], ["friend.tolerance=0.5,1", "idle_floor=0.01,0.2"]),  # both change one number: built
        # a value that changes nothing from the base alone, but does together with another
        (["idle_floor=0"], ["friend.tolerance=0.5,1.5", "idle_floor=0,0.2"]),
        ([], ["decay=0.5,0.9", "friend.decay=0.7"]),  # friend's decay equal to the profile's
    ],
)
def test_a_grid_holds_the_numbers_each_combination_built_alone_has(
    base: list[str], specs: list[str]
) -> None:
    """Merged from its values (or built, where merging is not exact), every combination's
    numbers are those of its own profile built with its values as --set."""
    from avoidctl.analysis.sweep.grid import build_grid, combinations, parse_param
    from avoidctl.config.pipeline import Pipeline, load, with_overrides
    from avoidctl.step.names import Dominance, RelationshipName

    setup = load("default", base)
    params = [parse_param(s) for s in specs]
    grid = build_grid(setup, params, RelationshipName.friend, Dominance.high)
    keys = [p.key for p in params]
    for i, combo in enumerate(combinations(params)):
        sets = [f"{k}={v}" for k, v in zip(keys, combo, strict=True)]
        pipe = Pipeline.build(with_overrides(setup, sets), RelationshipName.friend, Dominance.high)
        p, av = pipe.params, pipe.animator.avoidance
        expected = {
            "decay": p.decay, "tolerance": p.tolerance, "max_dislike": p.max_dislike,
            "idle_floor": p.idle_floor, "speed_min": av.speed_min, "speed_max": av.speed_max,
            "speed_gain": av.speed_gain, "speed_cap": av.speed_cap,
            "total_s": av.curve.end_s + av.return_s, "approach_gain": p.approach_gain,
        }  # fmt: skip
        got = {name: float(grid.columns[name][i]) for name in expected if name in grid.columns}
        assert got == {name: expected[name] for name in got}, sets
        curve = grid.curve_of(int(grid.curve[i]))
        assert (curve.personal_space_cm, curve.b) == (p.personal_space_cm, p.b)
